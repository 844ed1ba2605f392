# For conda users. The pinned versions are those of requirements.lock / pyproject.toml.
name: aw
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      # Imported by aw.recording; also pinned in requirements.lock and pyproject.toml.
      - pyarrow==26.0.1
      - PyYAML==6.0.4
      - -e .
