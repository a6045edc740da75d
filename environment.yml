# conda users: `conda env create -f environment.yml && conda activate vpush`
# (the Makefile's .venv is the supported path; this pins the same Python and the same libraries)
name: vpush
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - -e .[dev]
