format: jb-book
root: book/intro
chapters:
  - file: book/learning_path
  - file: book/generated/pendulum
  - file: book/generated/modelling
  - file: book/generated/trajectory_optimisation
  - file: book/generated/results
  - file: book/generated/search
  - file: book/generated/fidelity
  - file: book/generated/beyond
  - file: book/generated/explore
  - file: book/generated/reproduction_notes
  - file: book/reproduction_history
  - file: book/how_to_rerun
  - file: book/glossary
  - file: book/references
