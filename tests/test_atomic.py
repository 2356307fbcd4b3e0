"""edwards.base.atomic: a file appears under its final name only when complete."""

import json
import os
import stat

import pytest

from edwards.base import atomic


def test_success_renames_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "sub" / "a.json"
    atomic.write_json(out, {"x": 1.5})
    assert json.loads(out.read_text()) == {"x": 1.5}
    assert sorted(p.name for p in out.parent.iterdir()) == ["a.json"]


def test_failure_leaves_neither_final_nor_temporary(tmp_path):
    out = tmp_path / "b.txt"
    with pytest.raises(RuntimeError):
        with atomic.atomic_path(out) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []


def test_failure_keeps_an_older_complete_file(tmp_path):
    out = tmp_path / "c.txt"
    out.write_text("old")
    with pytest.raises(ValueError):
        atomic.write_json(out, {"x": float("nan")})  # NaN refused before anything is renamed
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["c.txt"]


def test_temporary_keeps_the_suffix_and_mode_follows_umask(tmp_path):
    out = tmp_path / "fig.pdf"
    with atomic.atomic_path(out) as tmp:
        assert tmp.suffix == ".pdf" and tmp.parent == tmp_path and tmp.name.startswith(".")
        tmp.write_bytes(b"%PDF-")
    old = os.umask(0o022)
    os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~old
