# Weights lock: sha256, size and source revision of each weight file, recorded by `snakemake weights`
# (or `python -m afa.pvr fetch NAME`) and by the first load of a file; every later load checks it.
# Commit this file. To accept a different file on purpose, delete its entry and load it again.
{}
