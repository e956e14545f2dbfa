# The SO-101 twin with the policies on both cameras, the paper's two views (docs/twin.md):
#   snakemake --cores 2 twin --configfile config/so101-twin.yaml config/so101-twin-both.yaml
# Everything else as config/so101-twin.yaml (config files merge key by key). Each frame is the top and the wrist
# view side by side; the PVR encodes each view on its own and the two token grids are one token set (AFA: one
# query over both views; the PVR's own feature: the mean of the two views' global features). docs/paper-protocol.md.
twin:
  camera: both
