"""afa.core.codehash: the modules a script's job runs, and a hash blind to comments, formatting and docstrings."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from afa.core.codehash import CodeGraph, code_hash

ROOT = Path(__file__).resolve().parents[2]


def _copy(tmp_path: Path) -> tuple[Path, Path]:
    pkg = tmp_path / "afa"
    shutil.copytree(ROOT / "afa", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    scripts = tmp_path / "scripts"
    shutil.copytree(ROOT / "workflow" / "scripts", scripts)
    return pkg, scripts


def test_modules_follow_imports_including_those_inside_functions():
    g = CodeGraph(ROOT / "afa")
    features = g.job_modules(ROOT / "workflow/scripts/features.py")
    assert {"afa.pvr.features", "afa.io.features", "afa.pvr.registry", "afa", "afa.io"} <= features
    assert "afa.evaluation.evaluate" not in features and "afa.policy.train" not in features and "afa.sim.metaworld" not in features
    # one pooling's jobs see that pooling's module and the shared ones, not the other poolings
    train_ss = g.job_modules(ROOT / "workflow/scripts/train.py", "afa.policy.pooling.spatial_softmax")
    assert {"afa.policy.train", "afa.policy.pooling", "afa.policy.pooling.base", "afa.policy.pooling.spatial_softmax"} <= train_ss
    assert not {"afa.policy.pooling.afa", "afa.policy.pooling.token_learner", "afa.policy.pooling.global_feature"} & train_ss


def test_hash_ignores_comments_formatting_and_docstrings_but_not_code(tmp_path):
    pkg, scripts = _copy(tmp_path)
    script = scripts / "evaluate.py"
    before = code_hash(script, root=pkg)
    target = pkg / "evaluation" / "evaluate.py"
    text = target.read_text()
    target.write_text(
        '"""Another docstring."""\n# a comment\n\n\n' + text.split('"""', 2)[2].lstrip("\n") + "\n\n# end\n"
    )
    assert code_hash(script, root=pkg) == before
    target.write_text(text + "\nCHANGED = 1\n")
    assert code_hash(script, root=pkg) != before
    # a module the job does not import changes nothing
    target.write_text(text)
    (pkg / "policy" / "train.py").write_text((pkg / "policy" / "train.py").read_text() + "\nCHANGED = 1\n")
    assert code_hash(script, root=pkg) == before


def test_the_disk_cache_gives_the_computed_hash_and_misses_after_any_edit(tmp_path, monkeypatch):
    """A cached hash is the one computed without the cache; an edit that keeps the size and puts the mtime
    back still misses (the key holds the ctime); a broken or unwritable cache file only costs the parse."""
    import os

    from afa.core import codehash

    pkg, scripts = _copy(tmp_path)
    script = scripts / "evaluate.py"
    cache = tmp_path / "cache" / "codehash.json"
    monkeypatch.setenv("AFA_CODEHASH_CACHE", str(cache))
    codehash._LOADED.clear()
    graph = CodeGraph(pkg)
    first = code_hash(script, root=pkg)
    assert first == codehash._compute(script, None, graph) and cache.is_file()
    codehash._LOADED.clear()  # a new process: read back from the file
    assert code_hash(script, root=pkg) == first and len(json.loads(cache.read_text())) == 1
    target = pkg / "evaluation" / "evaluate.py"
    text, st = target.read_text(), target.stat()
    edited = text.replace("steps/s", "steps/S", 1)
    assert edited != text and len(edited) == len(text)
    target.write_text(edited)
    os.utime(target, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert target.stat().st_mtime_ns == st.st_mtime_ns and target.stat().st_size == st.st_size
    second = code_hash(script, root=pkg)
    assert second != first and second == codehash._compute(script, None, CodeGraph(pkg))
    cache.write_text("{half a fi")
    codehash._LOADED.clear()
    assert code_hash(script, root=pkg) == second
    monkeypatch.setenv("AFA_CODEHASH_CACHE", str(tmp_path / "a-file" / "codehash.json"))
    (tmp_path / "a-file").write_text("not a folder")
    codehash._LOADED.clear()
    assert code_hash(script, root=pkg) == second
    assert not list(tmp_path.rglob("*.tmp"))
