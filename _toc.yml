format: jb-book
root: book/index
defaults:
  numbered: true  # chapter numbers, and equations numbered (chapter.n), apart from the paper's
chapters:
  - file: book/01_introduction
  - file: book/02_iqc_framework
  - file: book/03_nominal_design
  - file: book/04_robust_design
  - file: book/05_engine_bench
  - file: book/06_uio_extension
  - file: book/07_claims_family
  - file: book/08_multipliers
  - file: book/09_feedthrough
  - file: book/10_dynamic_aw
  - file: book/appendix
  - file: book/appendix_multipliers
  - file: book/appendix_feedthrough
  - file: book/appendix_dynamic
  - file: book/references
