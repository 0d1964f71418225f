# Releases: results/{release}/ is finished (MANIFEST written) when every default target exists;
# after that, a run that would rewrite any of its files is refused (see hapfid.release).
import os

from snakemake.exceptions import WorkflowError

from hapfid.release import release_guard_message, write_manifest


onstart:
    if not config.get("force_release", False):
        planned = [str(f) for job in workflow.dag.needrun_jobs() for f in job.output]
        refusal = release_guard_message(OUT, planned)
        if refusal:
            raise WorkflowError(refusal)


onsuccess:
    if all(os.path.exists(f) for f in rules.all.input):
        print(f"release finished: {write_manifest(OUT)}")
