# Software environment of every rule (conda users): the package with its pinned dependencies.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ../..
