# For conda users. The pinned versions are those of requirements.lock / pyproject.toml.
name: aw
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      - -e .
