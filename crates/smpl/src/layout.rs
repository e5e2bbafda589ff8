//! Assembles a [`Model`] from the named fields of an SMPL-layout file (pkl or npz) and back.

use std::collections::HashMap;

use crate::error::SmplError;
use crate::family::{Family, HandSpace, Landmarks, ModelType, TexCoords, HAND_DIM};
use crate::joints;
use crate::model::{Gender, Model};
use bodykit_io::array::{Array, Field};
use bodykit_io::npz::{expect_array, expect_field};

/// SMPL+H finger chains (15 per hand after the 22 body joints), in AMASS order.
const SMPLH_FINGERS: [&str; 5] = ["index", "middle", "pinky", "ring", "thumb"];

/// Default joint names when a file carries none.
pub fn default_joint_names(k: usize) -> Vec<String> {
    match k {
        24 => joints::NAMES.iter().map(|s| s.to_string()).collect(),
        52 => {
            let mut names: Vec<String> =
                joints::NAMES[..22].iter().map(|s| s.to_string()).collect();
            for side in ["left", "right"] {
                for finger in SMPLH_FINGERS {
                    for link in 1..=3 {
                        names.push(format!("{side}_{finger}{link}"));
                    }
                }
            }
            names
        }
        _ => (0..k).map(|j| format!("joint_{j}")).collect(),
    }
}

/// Guesses the gender from a file path: `..._f_...`, `female`, `male` (e.g. AMASS's `smplh/female/model.npz`).
pub fn gender_from_name(name: &str) -> Gender {
    let path = name.to_ascii_lowercase();
    if path.contains("female") || path.contains("_f_") || path.contains("_f.") {
        Gender::Female
    } else if path.contains("male") || path.contains("_m_") || path.contains("_m.") {
        Gender::Male
    } else {
        Gender::Neutral
    }
}

/// Builds and validates a model from the fields of `file`.
pub fn model_from_fields(fields: &HashMap<String, Field>, file: &str) -> Result<Model, SmplError> {
    let get = |key: &str| expect_field(fields, file, key);
    let array = |key: &str| expect_array(fields, file, key);
    let expect =
        |key: &str, a: &Array, dims: &[Option<usize>], text: &str| -> Result<(), SmplError> {
            let ok = a.shape.len() == dims.len()
                && a.shape
                    .iter()
                    .zip(dims)
                    .all(|(&s, d)| d.is_none_or(|d| d == s));
            if ok {
                Ok(())
            } else {
                Err(SmplError::shape(file, key, text, a.shape_str()))
            }
        };

    let vt = array("v_template")?;
    expect("v_template", vt, &[None, Some(3)], "(N, 3)")?;
    let n = vt.shape[0];
    let kt = array("kintree_table")?;
    expect("kintree_table", kt, &[Some(2), None], "(2, K)")?;
    let k = kt.shape[1];
    let parents = parents_from_kintree(kt, file)?;

    let f = array("f")?;
    expect("f", f, &[None, Some(3)], "(F, 3)")?;
    let sd = array("shapedirs")?;
    expect(
        "shapedirs",
        sd,
        &[Some(n), Some(3), None],
        &format!("({n}, 3, num_betas)"),
    )?;
    let pd = array("posedirs")?;
    let npf = 9 * k.saturating_sub(1);
    expect(
        "posedirs",
        pd,
        &[Some(n), Some(3), Some(npf)],
        &format!("({n}, 3, {npf}) for {k} joints"),
    )?;
    let w = array("weights")?;
    expect("weights", w, &[Some(n), Some(k)], &format!("({n}, {k})"))?;

    let j_regressor = match get("J_regressor")? {
        Field::Sparse(m) => {
            if m.shape != (k, n) {
                return Err(SmplError::shape(
                    file,
                    "J_regressor",
                    format!("({k}, {n})"),
                    format!("({}, {})", m.shape.0, m.shape.1),
                ));
            }
            let mut rows = vec![Vec::new(); k];
            for col in 0..n {
                for p in m.indptr[col]..m.indptr[col + 1] {
                    if m.data[p] != 0.0 {
                        rows[m.indices[p]].push((col as u32, m.data[p]));
                    }
                }
            }
            rows
        }
        Field::Array(a) => {
            expect(
                "J_regressor",
                a,
                &[Some(k), Some(n)],
                &format!("({k}, {n})"),
            )?;
            a.data
                .chunks_exact(n)
                .map(|row| {
                    row.iter()
                        .enumerate()
                        .filter(|(_, &x)| x != 0.0)
                        .map(|(v, &x)| (v as u32, x))
                        .collect()
                })
                .collect()
        }
        other => {
            return Err(SmplError::shape(
                file,
                "J_regressor",
                format!("({k}, {n})"),
                other.describe(),
            ))
        }
    };

    let faces = triangles(file, "f", f, n, "a vertex index")?;

    let joint_names = match fields.get("joint_names") {
        Some(Field::Text(t)) if t.len() == k => t.clone(),
        Some(Field::Text(t)) => {
            return Err(SmplError::shape(
                file,
                "joint_names",
                format!("({k},)"),
                format!("({},)", t.len()),
            ))
        }
        _ => default_joint_names(k),
    };
    let gender = match fields.get("gender") {
        Some(Field::Text(t)) => t
            .first()
            .and_then(|g| Gender::parse(g))
            .unwrap_or_else(|| gender_from_name(file)),
        _ => gender_from_name(file),
    };

    let family = family_from_fields(fields, file, k, sd.shape[2])?;
    let model = Model {
        v_template: crate::points::from_flat(&vt.data),
        faces,
        shapedirs: sd.data.clone(),
        num_betas: sd.shape[2],
        posedirs: pd.data.clone(),
        j_regressor,
        weights: w.data.clone(),
        parents,
        joint_names,
        gender,
        source: file.to_string(),
        family,
    };
    model.validate()?;
    Ok(model)
}

/// Width of SMPL-X 2020's `shapedirs`: 300 shape then 100 expression columns.
const SMPLX_2020_COLUMNS: usize = 400;
/// Shape columns of SMPL-X v1.0 (10 shape then 10 expression), as smplx splits any
/// `shapedirs` narrower than 400.
const SMPLX_V1_SHAPE: usize = 10;

/// The family data of a model with `k` joints and `columns` shapedirs columns: SMPL-X's
/// expression split, hand PCA, landmarks and UVs. Arrays of another family (MANO's single
/// `hands_components`, FLAME's landmarks on a head tree) are errors naming them.
fn family_from_fields(
    fields: &HashMap<String, Field>,
    file: &str,
    k: usize,
    columns: usize,
) -> Result<Family, SmplError> {
    let model_type = ModelType::of_joints(k);
    if fields.contains_key("hands_components") {
        return Err(SmplError::value(
            file,
            "hands_components",
            "one hand's PCA: this is a MANO hand model, not SMPL, SMPL+H or SMPL-X",
        ));
    }
    let num_expression = match model_type {
        ModelType::SmplX if columns == SMPLX_2020_COLUMNS => 100,
        ModelType::SmplX if columns <= 2 * SMPLX_V1_SHAPE => columns.saturating_sub(SMPLX_V1_SHAPE),
        ModelType::SmplX => {
            return Err(SmplError::shape(
                file,
                "shapedirs",
                "(N, 3, 20) (v1.0: 10 shape + 10 expression) or (N, 3, 400) (2020: 300 + 100)",
                format!("(N, 3, {columns})"),
            ))
        }
        _ => 0,
    };
    let hand_keys = [
        "hands_componentsl",
        "hands_componentsr",
        "hands_meanl",
        "hands_meanr",
    ];
    let hands = if hand_keys.iter().any(|key| fields.contains_key(*key)) {
        if model_type == ModelType::Smpl {
            return Err(SmplError::value(
                file,
                "hands_componentsl",
                format!("hand pose spaces belong to SMPL+H (52 joints) or SMPL-X (55), this tree has {k}"),
            ));
        }
        let hand = |side: &str| -> Result<HandSpace, SmplError> {
            let comps = expect_array(fields, file, &format!("hands_components{side}"))?;
            let mean = expect_array(fields, file, &format!("hands_mean{side}"))?;
            if comps.shape.len() != 2 || comps.shape[1] != HAND_DIM || comps.shape[0] > HAND_DIM {
                return Err(SmplError::shape(
                    file,
                    format!("hands_components{side}"),
                    "(C, 45), C <= 45",
                    comps.shape_str(),
                ));
            }
            if mean.data.len() != HAND_DIM {
                return Err(SmplError::shape(
                    file,
                    format!("hands_mean{side}"),
                    "(45,)",
                    mean.shape_str(),
                ));
            }
            Ok(HandSpace {
                components: comps.data.clone(),
                mean: mean.data.clone(),
            })
        };
        Some([hand("l")?, hand("r")?])
    } else {
        None
    };
    let landmarks = if fields.contains_key("lmk_faces_idx") {
        if model_type != ModelType::SmplX {
            return Err(SmplError::value(
                file,
                "lmk_faces_idx",
                format!("face landmarks belong to SMPL-X (55 joints), this tree has {k} (a FLAME head?)"),
            ));
        }
        let indices = |key: &str, a: &Array| -> Result<Vec<u32>, SmplError> {
            a.data
                .iter()
                .map(|&x| {
                    if x >= 0.0 && x.fract() == 0.0 && x <= u32::MAX as f64 {
                        Ok(x as u32)
                    } else {
                        Err(SmplError::value(file, key, format!("{x} is not an index")))
                    }
                })
                .collect()
        };
        let points = |key: &str, a: &Array| -> Result<Vec<[f64; 3]>, SmplError> {
            if a.shape.last() != Some(&3) {
                return Err(SmplError::shape(file, key, "(..., 3)", a.shape_str()));
            }
            Ok(a.data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
        };
        let faces_idx = indices(
            "lmk_faces_idx",
            expect_array(fields, file, "lmk_faces_idx")?,
        )?;
        let bary_coords = points(
            "lmk_bary_coords",
            expect_array(fields, file, "lmk_bary_coords")?,
        )?;
        let (dynamic_faces_idx, dynamic_bary_coords, dynamic_shape) =
            match fields.get("dynamic_lmk_faces_idx") {
                Some(Field::Array(d)) => {
                    if d.shape.len() != 2 {
                        return Err(SmplError::shape(
                            file,
                            "dynamic_lmk_faces_idx",
                            "(bins, C)",
                            d.shape_str(),
                        ));
                    }
                    let b = expect_array(fields, file, "dynamic_lmk_bary_coords")?;
                    (
                        indices("dynamic_lmk_faces_idx", d)?,
                        points("dynamic_lmk_bary_coords", b)?,
                        (d.shape[0], d.shape[1]),
                    )
                }
                _ => (Vec::new(), Vec::new(), (0, 0)),
            };
        Some(Landmarks {
            faces_idx,
            bary_coords,
            dynamic_faces_idx,
            dynamic_bary_coords,
            dynamic_shape,
        })
    } else {
        None
    };
    let tex_coords = match (fields.get("vt"), fields.get("ft")) {
        (Some(Field::Array(vt)), Some(Field::Array(ft))) => {
            if vt.shape.len() != 2 || vt.shape[1] != 2 {
                return Err(SmplError::shape(file, "vt", "(T, 2)", vt.shape_str()));
            }
            if ft.shape.len() != 2 || ft.shape[1] != 3 {
                return Err(SmplError::shape(file, "ft", "(F, 3)", ft.shape_str()));
            }
            let ft = triangles(file, "ft", ft, vt.shape[0], "an index into vt")?;
            Some(TexCoords {
                vt: vt.data.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
                ft,
            })
        }
        _ => None,
    };
    Ok(Family {
        num_expression,
        hands,
        landmarks,
        tex_coords,
    })
}

/// The rows of an (F, 3) index array `key` as triangles of indices below `len` (`what` says
/// into what, for the error).
fn triangles(
    file: &str,
    key: &str,
    a: &Array,
    len: usize,
    what: &str,
) -> Result<Vec<[u32; 3]>, SmplError> {
    let idx = |x: f64| {
        if x >= 0.0 && x < len as f64 && x.fract() == 0.0 {
            Ok(x as u32)
        } else {
            Err(SmplError::value(
                file,
                key,
                format!("face index {x} is not {what} < {len}"),
            ))
        }
    };
    a.data
        .chunks_exact(3)
        .map(|c| Ok([idx(c[0])?, idx(c[1])?, idx(c[2])?]))
        .collect()
}

/// Parents from a (2, K) kintree table: row 0 parents (root: 2³²−1 or −1), row 1 must be 0..K.
fn parents_from_kintree(kt: &Array, file: &str) -> Result<Vec<Option<usize>>, SmplError> {
    let k = kt.shape[1];
    let (par, ids) = kt.data.split_at(k);
    if ids.iter().enumerate().any(|(i, &x)| x != i as f64) {
        return Err(SmplError::value(
            file,
            "kintree_table",
            "row 1 must list the joints 0..K in order",
        ));
    }
    par.iter()
        .enumerate()
        .map(|(j, &p)| {
            if j == 0 {
                if p == -1.0 || p == 4294967295.0 {
                    Ok(None)
                } else {
                    Err(SmplError::value(
                        file,
                        "kintree_table",
                        format!("root parent is {p}, expected 4294967295 or -1"),
                    ))
                }
            } else if p >= 0.0 && p < j as f64 && p.fract() == 0.0 {
                Ok(Some(p as usize))
            } else {
                Err(SmplError::value(
                    file,
                    "kintree_table",
                    format!("joint {j} has parent {p}; need an index < {j}"),
                ))
            }
        })
        .collect()
}
