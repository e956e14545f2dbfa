# The SO-101 twin with the policies on the wrist camera instead of the top-down one (docs/twin.md):
#   snakemake --cores 2 twin --configfile config/so101-twin.yaml config/so101-twin-wrist.yaml
# Everything else as config/so101-twin.yaml (config files merge key by key). The wrist camera sees the box
# large from the home pose, where the top camera sees it as a 4 cm square among the arm's links.
twin:
  camera: wrist
