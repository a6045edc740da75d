# conda users: `conda env create -f environment.yml && conda activate vpush`
# (the Makefile's .venv is the supported path; this installs the same exact versions, requirements.lock)
name: vpush
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      - -e .   # resolved together with the pins above, so the pins hold
