//! Greedy marker selection (Sec 3.7): each step removes the marker whose removal costs least,
//! and every reported RMSE is the RMSE of the set left.

use bodykit_mosh::body::Body;
use bodykit_mosh::markerset_default;
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::selection::{greedy_elimination, rmse};
use bodykit_mosh::synth;
use bodykit_smpl::Model;

#[test]
fn each_step_removes_the_cheapest_marker() {
    let model = Model::load("default").unwrap();
    let body = Body::new(&model);
    let prior = PosePrior::for_joints(model.num_joints());
    let regs = synth::registrations(&model, &prior, 2, 1, 0.001, 7).unwrap();
    let layout = markerset_default::place(&model).unwrap();
    let candidates: Vec<(String, u32)> = layout
        .markers()
        .into_iter()
        .filter(|m| {
            [
                "LFHD", "RFHD", "C7", "STRN", "LKNE", "RKNE", "LWRA", "RWRA", "LANK",
            ]
            .contains(&m.label.as_str())
        })
        .map(|m| (m.label, m.vertex))
        .collect();
    assert_eq!(candidates.len(), 9);
    let mut seen = Vec::new();
    let steps = greedy_elimination(&body, &prior, &candidates, &regs, 7, |s| {
        seen.push(s.clone())
    })
    .unwrap();
    assert_eq!(steps, seen);
    assert_eq!(steps.iter().map(|s| s.count).collect::<Vec<_>>(), [9, 8, 7]);
    assert!(steps[0].removed.is_none());

    // The first removal is the argmin over all single removals, and its RMSE is that set's.
    let vids = |skip: &[&str]| -> Vec<u32> {
        candidates
            .iter()
            .filter(|(l, _)| !skip.contains(&l.as_str()))
            .map(|(_, v)| *v)
            .collect()
    };
    let removed = steps[1].removed.clone().unwrap();
    let chosen = rmse(&body, &prior, &vids(&[&removed]), &regs).unwrap();
    assert!(
        (chosen - steps[1].rmse).abs() < 1e-12,
        "{chosen} vs {}",
        steps[1].rmse
    );
    for (label, _) in &candidates {
        let other = rmse(&body, &prior, &vids(&[label]), &regs).unwrap();
        assert!(
            chosen <= other + 1e-12,
            "removing {label} costs {other} < {chosen} ({removed})"
        );
    }
    let all = rmse(&body, &prior, &vids(&[]), &regs).unwrap();
    assert!((all - steps[0].rmse).abs() < 1e-12);
    assert!(all.is_finite() && all > 0.0 && all < 0.1, "{all}");
}

#[test]
fn registrations_must_match_the_model() {
    let model = Model::load("default").unwrap();
    let body = Body::new(&model);
    let prior = PosePrior::for_joints(model.num_joints());
    let bad = vec![vec![glam::DVec3::ZERO; 10]];
    let err = greedy_elimination(
        &body,
        &prior,
        &[("A".into(), 0), ("B".into(), 1)],
        &bad,
        1,
        |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("13380 vertices"), "{err}");
}
