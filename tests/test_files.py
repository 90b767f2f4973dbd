"""runner_usd.files: the one home of atomic writes and plain JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from runner_usd import files


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    p = tmp_path / "a.json"
    files.atomic_write_bytes(p, b"old")
    with pytest.raises(TypeError):
        files.atomic_write_bytes(p, "not bytes")  # fails inside the write
    assert p.read_bytes() == b"old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.json"]


def test_write_json_is_sorted_plain_and_refuses_nan(tmp_path):
    p = files.write_json(tmp_path / "d.json", {"b": np.float32(1.5), "a": np.arange(3),
                                               "c": np.bool_(True), "p": tmp_path})
    assert p.read_text() == json.dumps({"a": [0, 1, 2], "b": 1.5, "c": True,
                                        "p": str(tmp_path)}, indent=2, sort_keys=True) + "\n"
    with pytest.raises(ValueError):
        files.write_json(tmp_path / "n.json", {"x": float("nan")})
    assert not (tmp_path / "n.json").exists()
    assert files.temp_path(tmp_path / "f.png", ".png").suffix == ".png"
