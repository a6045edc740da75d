format: jb-book
root: intro
parts:
  - caption: Protocol
    chapters:
      - file: chapters/00_protocol
  - caption: The study
    chapters:
      - file: chapters/01_train
      - file: chapters/02_collect
      - file: chapters/03_tsne
      - file: chapters/04_mjmpc
      - file: chapters/05_fit_tables
      - file: chapters/06_feasibility
      - file: chapters/07_wbc
      - file: chapters/08_human
      - file: chapters/09_discussion
      - file: chapters/10_experiments
  - caption: Reference
    chapters:
      - file: paper_map
