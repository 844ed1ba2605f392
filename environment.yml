# For conda users. The pinned versions are those of requirements.lock / pyproject.toml.
name: aw
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      # Imported by aw.io.recording; also pinned in requirements.lock and pyproject.toml.
      - pyarrow==26.0.1
      - PyYAML==6.0.4
      # The sweep engine (aw.study.sweep); also pinned in requirements.lock and pyproject.toml.
      - dask==2026.11.0
      - distributed==2026.11.0
      - tqdm==4.70.1
      - threadpoolctl==3.8.0
      - -e .
