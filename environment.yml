# Conda environment for hapfid (same pins as pyproject.toml; pip installs the package itself).
# conda env create -f environment.yml && conda activate hapfid && snakemake --cores 2
name: hapfid
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - numpy==2.4.6
      - scipy==1.17.1
      - pandas==3.1.2
      - pyarrow==26.0.1
      - matplotlib==3.11.2
      - cvxpy==1.9.3
      - clarabel==0.11.1
      - scs==3.3.2
      - statsmodels==0.15.0
      - pyserial==3.5
      - jsonschema==4.26.0
      - pyyaml==6.0.4
      - tqdm==4.70.1
      - snakemake==9.27.1
      - -e .
