# Software of every rule (used with --software-deployment-method conda):
# the cko package of this repository and its dependencies (pyproject.toml).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -c ../../constraints.txt
      - -e ../..
