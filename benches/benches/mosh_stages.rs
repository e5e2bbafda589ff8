//! MoSh stage I (12 frames, six graduated solves) and stage II (per-frame tracking) on a
//! synthetic CMU-41 sequence on the default model.

use bodykit_mosh::body::Body;
use bodykit_mosh::energy::Placement;
use bodykit_mosh::markerset_default;
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::stage1::{self, Stage1Options};
use bodykit_mosh::stage2::{Stage2Options, Tracker};
use bodykit_mosh::synth::{self, SynthOptions};
use bodykit_smpl::Model;
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let model = Model::load("default").expect("default model");
    let layout = markerset_default::place(&model).expect("cmu41 layout");
    let (labels, placements) = Placement::from_layout(&layout);
    let prior = PosePrior::for_joints(model.num_joints());
    let seq = synth::generate(
        &model,
        &labels,
        &placements,
        &prior,
        &SynthOptions::default(),
    )
    .unwrap();
    let body = Body::new(&model);

    let mut g = c.benchmark_group("mosh");
    g.sample_size(10);
    g.bench_function("stage1_12_frames", |b| {
        b.iter(|| {
            stage1::fit_shape(
                &body,
                &placements,
                &seq.data.frames,
                &prior,
                &Stage1Options::default(),
            )
            .unwrap()
        })
    });
    let shape = stage1::fit_shape(
        &body,
        &placements,
        &seq.data.frames,
        &prior,
        &Stage1Options::default(),
    )
    .unwrap();
    let tracker = Tracker::new(
        &body,
        &shape.betas,
        &shape.attachments,
        &prior,
        vec![1.0; placements.len()],
    );
    for soft in [false, true] {
        let opts = Stage2Options {
            soft_tissue: soft,
            ..Stage2Options::default()
        };
        let name = if soft {
            "stage2_120_frames_soft_tissue"
        } else {
            "stage2_120_frames"
        };
        g.bench_function(name, |b| {
            b.iter(|| tracker.run(&seq.data.frames, &opts).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
