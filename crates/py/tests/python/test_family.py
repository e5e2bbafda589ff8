"""BodyModel on SMPL+H and SMPL-X files: against smplx 0.1.28's outputs on the same files and
keywords (testdata/smpl/family, made by crates/smpl/scripts/family_fixtures.py), against
`bodykit forward` on the same inputs, and its errors for keywords the model type lacks."""

import numpy as np
import pytest

import bodykit

# Each model file and the smplx reference of its cases (a layout's pkl and npz hold one model).
FILES = [
    ("smplh.pkl", "smplh_ref.npz"),
    ("smplh_amass.npz", "smplh_amass_ref.npz"),
    ("smplx_v1.npz", "smplx_v1_ref.npz"),
    ("smplx_v1.pkl", "smplx_v1_ref.npz"),
    ("smplx_2020.npz", "smplx_2020_ref.npz"),
]
KEYWORDS = ("betas", "global_orient", "body_pose", "left_hand_pose", "right_hand_pose",
            "jaw_pose", "leye_pose", "reye_pose", "expression", "transl")


@pytest.fixture(scope="module")
def family(testdata):
    return testdata / "smpl" / "family"


def cases(path):
    """Each smplx call of a reference: (constructor options, keywords, vertices, joints,
    landmarks or None)."""
    with np.load(path) as d:
        data = {k: d[k] for k in d.files}
    i = 0
    while f"{i}_options" in data:
        use_pca, comps, flat = data[f"{i}_options"][:3]  # then smplx's num_betas, num_expression
        options = dict(use_pca=bool(use_pca), num_pca_comps=int(comps), flat_hand_mean=bool(flat))
        keywords = {k: data[f"{i}_{k}"] for k in KEYWORDS if f"{i}_{k}" in data}
        yield (options, keywords, data[f"{i}_vertices"], data[f"{i}_joints"],
               data.get(f"{i}_landmarks"))
        i += 1


def close(actual, expected, atol):
    np.testing.assert_allclose(actual, np.reshape(expected, actual.shape), rtol=0, atol=atol)


@pytest.mark.parametrize("file, reference", FILES)
def test_forward_matches_smplx(family, file, reference):
    runs = list(cases(family / reference))
    assert runs, "the reference has its cases"
    for options, keywords, vertices, joints, landmarks in runs:
        model = bodykit.BodyModel(family / file, **options)
        for dtype, atol in [(np.float64, 1e-6), (np.float32, 1e-4)]:
            out = model(**{k: v.astype(dtype) for k, v in keywords.items()})
            assert out.vertices.dtype == out.joints.dtype == dtype
            close(out.vertices, vertices, atol)
            close(out.joints, joints, atol)
            if landmarks is None:
                assert out.landmarks is None
            else:
                assert out.landmarks.dtype == dtype
                close(out.landmarks, landmarks, atol)


def test_keywords_cover_hands_face_and_expression(family):
    # The references exercise every family keyword and both hand spaces, so the comparison
    # above reaches each of them.
    seen, pca = set(), set()
    for _, reference in FILES:
        for options, keywords, *_ in cases(family / reference):
            seen |= set(keywords)
            pca.add(options["use_pca"])
    assert seen == set(KEYWORDS) and pca == {True, False}, (seen, pca)


@pytest.mark.parametrize("file, reference", FILES)
def test_forward_matches_cli(family, file, reference, cli, tmp_path):
    for c, (options, keywords, *_) in enumerate(cases(family / reference)):
        keywords = {k: v.astype(np.float32) for k, v in keywords.items()}
        np.savez(tmp_path / f"{c}.npz", **keywords)
        # The CLI takes 45 values per hand as axis-angle, else `--num-pca-comps` coefficients.
        args = ["--num-pca-comps", options["num_pca_comps"]] if options["use_pca"] else []
        args += ["--flat-hand-mean"] if options["flat_hand_mean"] else []
        cli("forward", "--model", family / file, "--params", tmp_path / f"{c}.npz", *args,
            "-o", tmp_path / f"{c}_out.npz")
        out = bodykit.BodyModel(family / file, **options)(**keywords)
        with np.load(tmp_path / f"{c}_out.npz") as expected:
            close(out.vertices, expected["vertices"], 1e-6)
            close(out.joints, expected["joints"], 1e-6)
            if out.landmarks is not None:
                close(out.landmarks, expected["landmarks"], 1e-6)


def test_attributes(family):
    h = bodykit.BodyModel(family / "smplh.pkl")
    assert (h.model_type, h.num_joints, h.num_betas, h.num_expression_coeffs) == ("smplh", 52, 16, 0)
    x = bodykit.BodyModel(family / "smplx_2020.npz")
    assert (x.model_type, x.num_joints, x.num_betas, x.num_expression_coeffs) == ("smplx", 55, 300, 100)
    assert bodykit.BodyModel().model_type == "smpl"
    assert bodykit.BodyModel().num_expression_coeffs == 0
    assert "smplx" in repr(x)
    out = x(expression=np.zeros((4, 100)))
    assert out.vertices.shape == (4, x.num_vertices, 3) and out.landmarks.shape[::2] == (4, 3)


@pytest.mark.parametrize("file, options, kwargs", [
    ("default", {}, dict(jaw_pose=np.zeros((1, 3)))),
    ("default", {}, dict(left_hand_pose=np.zeros((1, 6)))),
    ("default", {}, dict(expression=np.zeros((1, 10)))),
    ("smplh.pkl", {}, dict(jaw_pose=np.zeros((1, 3)))),
    ("smplh.pkl", {}, dict(reye_pose=np.zeros((1, 3)))),
    ("smplh.pkl", {}, dict(expression=np.zeros((1, 10)))),
    ("smplh.pkl", {}, dict(left_hand_pose=np.zeros((1, 45)))),
    ("smplh.pkl", dict(num_pca_comps=46), dict(right_hand_pose=np.zeros((1, 46)))),
    ("smplx_v1.npz", {}, dict(expression=np.zeros((1, 11)))),
    ("smplx_v1.npz", {}, dict(body_pose=np.zeros((1, 69)))),
])
def test_keyword_the_model_lacks_raises_parameter_error(family, file, options, kwargs):
    path = file if file == "default" else family / file
    model = bodykit.BodyModel(path, **options)
    with pytest.raises(bodykit.ParameterError) as e:
        model(**kwargs)
    assert isinstance(e.value, bodykit.Error)
    name = "num_pca_comps" if "num_pca_comps" in options else next(iter(kwargs))
    assert name in str(e.value), str(e.value)
