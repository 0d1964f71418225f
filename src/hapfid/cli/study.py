"""``hapfid study``: plan a perception study (power by simulation) and write its schedules."""

from __future__ import annotations

import argparse
import sys

from ._registry import Runner, subcommand
from ._types import add_budget, budget, file_name, integer, number, output_dir
from ._types import levels as level_list

__all__: list[str] = []

_EXPERIMENTS = ("delay_stiffness", "delay_damping", "cutoff_damping")
_EPILOG = """\
plan: simulates studies with synthetic participants (Weber-fraction noise, a participant bias,
the start-extreme bias, the tunable's grid) centred on --effect, analyses each as the workflow
does, and reports the power of the repeated-measures ANOVA and of the participant-aware
regression, with the smallest N reaching --target-power. Effects:
  delay_*:        slope=<per ms>,intercept=<at 0 ms>   e.g. slope=-0.025,intercept=1.5
  cutoff_damping: low=,high=,mid=<log10 Hz>,slope=<per decade>
schedule: one CSV per participant in the trial-file schema, adjusted_value empty; fill it in
during the session and put the files in data/perception/ (the workflow validates them).
Example:
  hapfid study plan --experiment delay_damping --participants 8 --trials-per-level 2
  hapfid study schedule --experiment all --participants 16 --seed 7 -o data/perception
"""


@subcommand("study", "plan a perception study (power) and write its trial schedules")
def _study(parser: argparse.ArgumentParser) -> Runner:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")

    plan = actions.add_parser("plan", help="power to detect an effect, smallest N for a target")
    plan.add_argument("--experiment", required=True, choices=_EXPERIMENTS)
    plan.add_argument("--participants", type=integer(at_least=3), required=True,
                      help="N to report (>= 3: participant-aware intervals)")
    plan.add_argument("--trials-per-level", type=integer(at_least=2, even=True), default=2,
                      help="trials per participant and level, even (default 2, the paper's)")
    plan.add_argument("--effect", default="", help="key=value pairs (see below)")
    plan.add_argument("--levels", default=None, type=level_list,
                      help="comma-separated levels in ms or Hz (default: the paper's six)")
    plan.add_argument("--weber", type=number(above=0), default=None,
                      help="Weber fraction (default 0.039 stiffness, 0.147 damping)")
    plan.add_argument("--bias-sd", type=number(at_least=0), default=None,
                      help="sd of a participant's bias, a fraction of the value "
                           "(default 0.05 stiffness, 0.15 damping)")
    plan.add_argument("--start-bias-steps", type=number(at_least=0), default=0.5,
                      help="steps a setting stops short on its start side (default 0.5)")
    plan.add_argument("--studies", type=integer(at_least=1), default=200,
                      help="simulated studies per N")
    plan.add_argument("--alpha", type=number(above=0, below=1), default=0.05,
                      help="level of the tests")
    plan.add_argument("--target-power", type=number(above=0, below=1), default=0.8)
    plan.add_argument("--max-participants", type=integer(at_least=3), default=60)
    plan.add_argument("--seed", type=integer(at_least=0), default=0)
    add_budget(plan)
    plan.set_defaults(_action=_run_plan)

    sched = actions.add_parser("schedule", help="one trial schedule per participant")
    sched.add_argument("--experiment", required=True, nargs="+",
                       help=f"one or more of {', '.join(_EXPERIMENTS)}, or all")
    sched.add_argument("--participants", type=integer(at_least=1), required=True)
    sched.add_argument("--trials-per-level", type=integer(at_least=2, even=True), default=2)
    sched.add_argument("--seed", type=integer(at_least=0), required=True)
    sched.add_argument("--levels", action="append", default=[], metavar="EXPERIMENT=V,V,...",
                       type=_experiment_levels,
                       help="levels of one experiment in ms or Hz (default: the paper's)")
    sched.add_argument("--prefix", default="P", type=file_name("participant prefix"),
                       help="participant identifiers PREFIX01, ...")
    sched.add_argument("-o", "--out-dir", required=True, type=output_dir,
                       help="directory for the CSV files")
    sched.set_defaults(_action=_run_schedule)
    return lambda args: args._action(args)


def _experiment_levels(text: str) -> tuple[str, tuple[float, ...]]:
    name, sep, values = text.partition("=")
    if not sep or name not in _EXPERIMENTS:
        raise argparse.ArgumentTypeError(f"{text!r}: use EXPERIMENT=V,V,... with EXPERIMENT "
                                         f"one of {', '.join(_EXPERIMENTS)}")
    return name, level_list(values)


def _run_plan(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ..budget import study_plan_estimate
    from ..perception.experiments import experiment
    from ..perception.planning import DEFAULT_LEVELS, DEFAULT_MODELS, Effect, plan_study

    budget(args).check(study_plan_estimate(args.participants, args.max_participants,
                                           args.studies),
                       f"--participants {args.participants} --max-participants "
                       f"{args.max_participants} --studies {args.studies}")
    levels = args.levels
    try:
        effect = Effect.parse(args.experiment, args.effect)
        spec = DEFAULT_MODELS[args.experiment]
        if args.weber is not None:
            spec = replace(spec, weber_fraction=args.weber)
        if args.bias_sd is not None:
            spec = replace(spec, participant_bias_sd_fraction=args.bias_sd)

        def progress(r):
            print(f"  N = {r.participants:3d}: ANOVA {r.anova:.3f}, regression {r.regression:.3f}",
                  file=sys.stderr)

        here, smallest, curve = plan_study(
            effect, args.participants, args.trials_per_level, target_power=args.target_power,
            max_participants=args.max_participants, progress=progress,
            levels=levels, spec=spec, start_bias_steps=args.start_bias_steps,
            studies=args.studies, alpha=args.alpha, seed=args.seed,
        )
    except ValueError as exc:
        print(f"hapfid study plan: {exc}", file=sys.stderr)
        return 2
    exp = experiment(args.experiment)
    shown = ", ".join(f"{k}={v:g}" for k, v in effect.parameters.items())
    unit = "ms" if exp.condition == "delay" else "Hz"
    lv = levels or DEFAULT_LEVELS[args.experiment]
    regression = ("slope interval excludes 0" if exp.model == "linear"
                  else "B_highf - B_lowf interval excludes 0")
    se = (0.25 / args.studies) ** 0.5
    print(f"{args.experiment}: effect {shown} ({exp.quantity_unit}); levels "
          f"{', '.join(f'{v:g}' for v in lv)} {unit}; Weber fraction {spec.weber_fraction:g}, "
          f"participant bias sd {spec.participant_bias_sd_fraction:g}, start bias "
          f"{args.start_bias_steps:g} steps of {spec.step:g} {exp.quantity_unit}")
    print(f"{args.studies} simulated studies per N, tests at alpha = {args.alpha:g} "
          f"(Monte Carlo se of a power <= {se:.3f})")
    print(f"{'N':>4} {'trials/level':>12} {'ANOVA':>7} {'regression':>11}")
    for r in curve:
        mark = " <- requested" if r.participants == args.participants else ""
        print(f"{r.participants:>4} {r.trials_per_level:>12} {r.anova:>7.3f} "
              f"{r.regression:>11.3f}{mark}")
    print(f"power at N = {args.participants}: ANOVA {here.anova:.3f}, regression "
          f"({regression}) {here.regression:.3f}")
    for test, n in smallest.items():
        text = (f"{n}" if n is not None
                else f"not reached by N = {args.max_participants}")
        print(f"smallest N with power >= {args.target_power:g} ({test}): {text}")
    return 0


def _run_schedule(args: argparse.Namespace) -> int:
    from ..perception.planning import schedule_trials, write_schedules

    names = list(_EXPERIMENTS) if args.experiment == ["all"] else args.experiment
    try:
        unknown = [n for n in names if n not in _EXPERIMENTS]
        if unknown:
            raise ValueError(f"unknown experiment(s) {', '.join(unknown)}; use "
                             f"{', '.join(_EXPERIMENTS)} or all")
        levels = dict(args.levels)
        unscheduled = sorted(set(levels) - set(names))
        if unscheduled:
            raise ValueError(f"--levels {', '.join(unscheduled)}: not a scheduled experiment "
                             "(add it to --experiment)")
        schedules = schedule_trials(names, args.participants,
                                    trials_per_level=args.trials_per_level, seed=args.seed,
                                    levels=levels, prefix=args.prefix)
        paths = write_schedules(schedules, args.out_dir)
    except (ValueError, FileExistsError) as exc:
        print(f"hapfid study schedule: {exc}", file=sys.stderr)
        return 2
    rows = sum(len(t) for t in schedules.values())
    print(f"wrote {len(paths)} schedules ({rows} trials of {', '.join(names)}) to "
          f"{args.out_dir}; fill in adjusted_value during each session", file=sys.stderr)
    return 0
