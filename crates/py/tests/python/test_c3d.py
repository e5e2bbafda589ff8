"""bodykit.c3d.read against ezc3d's readings of the same files (testdata/mocap/reference_ezc3d.json;
for the files ezc3d misreads, the `c3d` package's, crates/c3d/tests/c3d_reference_pyc3d.json, as
crates/c3d/tests/c3d_reference.rs does) and against `bodykit c3d export`."""

import json
from pathlib import Path

import numpy as np
import pytest

import bodykit


def references(testdata):
    second = Path(__file__).parents[3] / "c3d" / "tests" / "c3d_reference_pyc3d.json"
    fixed = {r["file"]: r for r in json.loads(second.read_text())}
    refs = json.loads((testdata / "mocap" / "reference_ezc3d.json").read_text())
    return [{**r, **fixed.get(r["file"], {})} for r in refs]


def test_points_match_ezc3d(testdata):
    for ref in references(testdata):
        c = bodykit.c3d.read(testdata / "mocap" / ref["file"])
        name = ref["file"]
        assert c["points"].shape == (ref["n_frames"], ref["n_points"], 3), name
        assert c["labels"] == ref["labels"], name
        assert c["rate"] == ref["point_rate"], name
        assert c["first_frame"] == ref["first_frame"], name
        assert c["file_units"] == ref["units"] and c["units"] == "m", name
        missing = np.isnan(c["points"][..., 0])
        assert (missing.mean() if missing.size else 0.0) == pytest.approx(ref["invalid_fraction"]), name
        for frame, expected in ref["sample_frames_m"].items():
            expected = np.array([[np.nan] * 3 if p is None else p for p in expected], dtype=float).reshape(-1, 3)
            np.testing.assert_allclose(c["points"][int(frame)], expected, atol=2e-6, err_msg=name)


def test_matches_cli_export(testdata, cli, tmp_path):
    path = testdata / "mocap" / "cmu_85_02.c3d"
    cli("c3d", "export", path, "-o", tmp_path / "markers.npz")
    expected = np.load(tmp_path / "markers.npz")
    c = bodykit.c3d.read(str(path))
    np.testing.assert_array_equal(c["points"], expected["marker_data"])
    assert c["labels"] == list(expected["marker_labels"])
    assert c["rate"] == float(expected["mocap_framerate"])


def test_parameters_analog_and_events(testdata):
    c = bodykit.c3d.read(testdata / "mocap" / "ezc3d_Vicon.c3d")
    params = c["parameters"]
    assert params["POINT"]["LABELS"][: len(c["labels"])] == c["labels"]
    assert c["analog"]["labels"] == params.get("ANALOG", {}).get("LABELS", [])
    assert c["analog"]["rate"] == (params["ANALOG"]["RATE"][0] if "ANALOG" in params else None)
    assert len(c["events"]["times"]) == len(c["events"]["labels"])


def test_errors_name_the_file(tmp_path):
    with pytest.raises(bodykit.C3dError, match="missing.c3d"):
        bodykit.c3d.read(tmp_path / "missing.c3d")
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"\x02\x51" + b"\x00" * 100)
    with pytest.raises(bodykit.C3dError, match="bad.c3d") as e:
        bodykit.c3d.read(bad)
    assert isinstance(e.value, bodykit.Error)
