//! Assembles a [`Model`] from the named fields of an SMPL-layout file (pkl or npz) and back.

use std::collections::HashMap;

use crate::error::SmplError;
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

    let faces = f
        .data
        .chunks_exact(3)
        .map(|c| {
            let idx = |x: f64| {
                if x >= 0.0 && x < n as f64 && x.fract() == 0.0 {
                    Ok(x as u32)
                } else {
                    Err(SmplError::value(
                        file,
                        "f",
                        format!("face index {x} is not a vertex index < {n}"),
                    ))
                }
            };
            Ok([idx(c[0])?, idx(c[1])?, idx(c[2])?])
        })
        .collect::<Result<Vec<_>, SmplError>>()?;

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
    };
    model.validate()?;
    Ok(model)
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
