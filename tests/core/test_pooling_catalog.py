"""The torch-free pooling catalog (afa.core.pooling_catalog) against the live registry (afa.policy.pooling)."""

import inspect
import shutil
import subprocess
import sys

import pytest

from afa.core.pooling_catalog import POOLING_DIR, check_pooling_params, pooling_catalog, pooling_facts


def test_catalog_equals_the_live_registry_for_every_pooling():
    from afa.policy.pooling import check_params, get_pooling, list_poolings

    catalog = pooling_catalog()
    assert sorted(catalog) == list_poolings()
    for name, facts in catalog.items():
        cls = get_pooling(name)
        assert facts.module == cls.__module__ and facts.class_name == cls.__name__, name
        assert facts.attention_source == cls.attention_source, name
        signature = [p for p in inspect.signature(cls.__init__).parameters if p not in ("self", "in_features", "grid")]
        assert list(facts.params) == signature, name
        for params in ({}, {p: None for p in signature}, {"no_such_argument": 1, **{p: 0 for p in signature[:1]}}):
            live = static = None
            try:
                check_params(name, params)
            except ValueError as err:
                live = str(err)
            try:
                check_pooling_params(name, params)
            except ValueError as err:
                static = str(err)
            assert live == static, (name, params)
        assert (live is not None) and "no_such_argument" in live  # the last case is a typo: both refuse it


def test_unknown_names_and_old_names_as_the_registry():
    from afa.policy.pooling import get_pooling

    assert pooling_facts("pvr").name == get_pooling("pvr").name == "global"  # checkpoints of older versions
    with pytest.raises(ValueError) as live:
        get_pooling("afaa")
    with pytest.raises(ValueError) as static:
        pooling_facts("afaa")
    assert str(live.value) == str(static.value) and "known poolings: afa, global, ss, tl" in str(static.value)


def test_a_new_pooling_file_is_read_with_what_it_inherits(tmp_path):
    """A pooling added as one file, subclassing another pooling without its own __init__ or attention source."""
    folder = tmp_path / "pooling"
    shutil.copytree(POOLING_DIR, folder, ignore=shutil.ignore_patterns("__pycache__"))
    (folder / "wide_afa.py").write_text(
        "from afa.policy.pooling.afa import AttentiveFeatureAggregation\n"
        "from afa.policy.pooling.base import register_pooling\n\n\n"
        '@register_pooling("wide")\n'
        "class WideAFA(AttentiveFeatureAggregation):\n"
        '    label = "PVR+WIDE"\n'
    )
    wide = pooling_facts("wide", folder)
    assert wide.module == "afa.policy.pooling.wide_afa" and wide.attention_source == "query"
    assert wide.params == pooling_facts("afa").params
    check_pooling_params("wide", {"head_dim": 32}, folder)
    with pytest.raises(ValueError, match=r"pooling_params.wide: unknown argument\(s\) \['keypoints'\]"):
        check_pooling_params("wide", {"keypoints": 8}, folder)
    (folder / "twice.py").write_text('@register_pooling("wide")\nclass Again:\n    pass\n')
    with pytest.raises(ValueError, match="registered twice"):
        pooling_catalog(folder)


def test_reading_the_catalog_imports_no_torch():
    """What the Snakefile reads while it is parsed: no torch import (seconds on every snakemake call)."""
    code = (
        "import sys\n"
        "from afa.core.pooling_catalog import pooling_catalog, check_pooling_params\n"
        "pooling_catalog(); check_pooling_params('afa', {'head_dim': 64})\n"
        "print(sorted(m for m in ('torch', 'numpy', 'timm') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
