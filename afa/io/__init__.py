"""The files the rules pass between stages: one module per artifact, each with its writer, its reader, its
dataset/column/attribute names and every decoder of that file, so no file has two parsers.

- :mod:`afa.io.demos` ``results/demos/{task}.h5``
- :mod:`afa.io.features` ``results/features/{pvr}/{task}.h5`` (and the analysis frames' caches)
- :mod:`afa.io.frames` ``results/analysis/frames/{task}.h5``
- :mod:`afa.io.masks` ``results/analysis/masks/{source}/{task}.h5``
- :mod:`afa.io.checkpoint` ``results/policies/.../policy.pt``
- :mod:`afa.io.rollouts` ``results/eval/.../rollouts.csv``
- :mod:`afa.io.metrics` ``results/analysis/metrics/.../seed{seed}.csv``
- :mod:`afa.io.manifest` ``resources/weights/manifest.yaml``
- :mod:`afa.io.common`: atomic writes, attribute decoding, errors that name the file and its rule.
"""

from afa.io.common import (
    ArtifactError,
    atomic_path,
    display_label,
    open_h5,
    parse_bool,
    plain_attrs,
    plain_value,
    rebuild_hint,
    require_file,
    stale_temporaries,
)

__all__ = [
    "ArtifactError",
    "atomic_path",
    "display_label",
    "open_h5",
    "parse_bool",
    "plain_attrs",
    "plain_value",
    "rebuild_hint",
    "require_file",
    "stale_temporaries",
]
