"""bodykit.mosh against `bodykit mosh` on the same capture, from a file and from arrays, with
its progress lines, Ctrl-C and errors."""

import json
import os
import signal

import numpy as np
import pytest

import bodykit

# A short, cheap fit: 12 frames, 2 of them for stage I, the neutral model.
OPTIONS = dict(frames="0:12", shape_frames=2, gender="neutral")


@pytest.fixture(scope="module")
def capture(testdata):
    return testdata / "mocap" / "cmu_85_02.c3d"


@pytest.fixture(scope="module")
def fitted(capture):
    lines = []
    return bodykit.mosh(capture, progress=lines.append, **OPTIONS), lines


def test_matches_cli(fitted, capture, cli, tmp_path):
    result, _ = fitted
    cli("mosh", capture, "--frames", "0:12", "--shape-frames", "2", "--gender", "neutral",
        "-o", tmp_path / "mosh.npz", "--report", tmp_path / "report.json")
    expected = np.load(tmp_path / "mosh.npz")
    for key in expected.files:
        if expected[key].dtype.kind == "U":
            assert np.array_equal(np.asarray(result[key]), expected[key]), key
        else:
            np.testing.assert_array_equal(result[key], expected[key], err_msg=key)
    report = json.loads((tmp_path / "report.json").read_text())
    drop = lambda r: {k: v for k, v in r.items() if k not in ("timings_s", "frames_per_s")}  # noqa: E731
    assert drop(result["report"]) == drop(report)


def test_layout_and_progress(fitted):
    result, lines = fitted
    t = 12
    assert result["poses"].shape == (t, 72) and result["trans"].shape == (t, 3)
    assert result["gender"] == "neutral" and result["mocap_framerate"] == 120.0
    assert result["marker_data"].shape == result["markers_sim"].shape
    assert result["report"]["observed_error_cm"] < 5
    assert any("frames at" in line for line in lines), lines


def test_arrays_fit_as_the_file(fitted, capture):
    c = bodykit.c3d.read(capture)
    from_dict = bodykit.mosh(c, progress=False, **OPTIONS)
    np.testing.assert_array_equal(from_dict["poses"], fitted[0]["poses"])
    from_arrays = bodykit.mosh(c["points"].astype(np.float32), labels=c["labels"], rate=c["rate"],
                               progress=False, **OPTIONS)
    assert from_arrays["poses"].shape == fitted[0]["poses"].shape


def test_ctrl_c_raises_keyboard_interrupt(capture):
    # Ctrl-C once the fit has started (at its first progress line, so whatever the machine's
    # load): the call raises instead of returning the fit.
    def interrupt(line):
        os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        bodykit.mosh(capture, progress=interrupt, **OPTIONS)


def test_errors(capture, tmp_path):
    with pytest.raises(bodykit.MoshError, match="no_such_layout.json"):
        bodykit.mosh(capture, markerset=str(tmp_path / "no_such_layout.json"), progress=False)
    with pytest.raises(bodykit.ParameterError, match="labels"):
        bodykit.mosh(np.zeros((3, 4, 3)), progress=False)
    with pytest.raises(bodykit.ParameterError, match="gender"):
        bodykit.mosh(capture, gender="other", progress=False)
    with pytest.raises(bodykit.C3dError, match="missing.c3d"):
        bodykit.mosh(tmp_path / "missing.c3d", progress=False)


def test_fit_rgbd_errors_name_the_file(tmp_path):
    png = tmp_path / "none.png"
    with pytest.raises(bodykit.FitError, match="CAM.json"):
        bodykit.fit_rgbd([png], [png], png, tmp_path / "CAM.json", progress=False)
