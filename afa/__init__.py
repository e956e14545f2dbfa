"""afa: robust visuomotor policies from frozen pre-trained visual representations.

Layers (imports only go downward):
  stages      demos, features, train, evaluate, analysis, report (one module each)
  parts       envs/ (MetaWorld wrapper, perturbations, textures, masks), policy
  foundations pvr/, pooling/, io, stats, utils
"""

__version__ = "0.1.0"
