# Jupyter Book 1 (Sphinx) configuration. The book is built offline by `make book`.
title: "Robust observer-based anti-windup: a reproducible study"
author: The aw developers
copyright: "2026"
only_build_toc_files: true
# Where chapters write their rerun recordings (relative to this file; aw.io.recording reads
# it). Each chapter links its recordings from here, and the build copies them to the HTML.
recordings_dir: book/_recordings
exclude_patterns: [".venv/*", "_build/*", "book/_ext/*", ".pytest_cache/*", ".ruff_cache/*", ".git/*", "**/.ipynb_checkpoints", "tests/*", "benchmarks/*", "data/*", "aw/*", "README.md"]

execute:
  # Every chapter is executed on every build: Jupyter Book's cache keys on notebook
  # content only and could show figures from older `aw` code.
  execute_notebooks: force
  timeout: 900
  allow_errors: false
  stderr_output: show
  exclude_patterns: []

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist
    - substitution

bibtex_bibfiles:
  - book/references.bib

sphinx:
  config:
    # list and citations share one author-year label (book/_ext/bib_style.py)
    bibtex_default_style: authoryear
    bibtex_reference_style: label
    nb_merge_streams: true
    # a numbered table (aw.io.tables.Table with a name) is a text/markdown output holding a
    # MyST list-table directive: parse such outputs as MyST
    nb_render_markdown_format: myst
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_show_copyright: false
    myst_heading_anchors: 3
    math_numfig: true
    numfig_secnum_depth: 1
  # MathJax served from the build output (book/_ext/offline_mathjax.py): renders offline;
  # one copy of each script and caption alt texts on figures (book/_ext/page_assets.py);
  # rerun's web viewer for the recordings, offline (book/_ext/rerun_viewer.py); the chapters
  # read (executed) two at a time (book/_ext/parallel_read.py, tools/build_book.py)
  local_extensions:
    offline_mathjax: book/_ext
    rerun_viewer: book/_ext
    page_assets: book/_ext
    bib_style: book/_ext
    parallel_read: book/_ext

html:
  use_repository_button: false
  use_issues_button: false
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  thebe: false

latex:
  latex_documents:
    targetname: book.tex
