//! Random body poses within per-joint limits, reproducible from a seed: the multi-pose data of
//! pose training and of the default model's correctives. Each joint's local rotation is
//! R = Rx(a) Ry(b) Rz(c) with (a, b, c) uniform in its limit box, returned as axis-angle θ.

use bodykit_autodiff::random::SplitMix64;
use bodykit_autodiff::rotation::{quat_mul, quat_to_axis_angle};
use bodykit_smpl::joints::NUM_JOINTS;

/// Euler-XYZ limits of one joint's local rotation relative to the rest pose (radians), in SMPL
/// axes: x = the subject's left, y = up, z = forward. |b| stays below π/2 so (a, b, c) is unique.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimit {
    /// Lower bounds of (a, b, c).
    pub min: [f64; 3],
    /// Upper bounds of (a, b, c).
    pub max: [f64; 3],
}

const fn lim(x: (f64, f64), y: (f64, f64), z: (f64, f64)) -> JointLimit {
    JointLimit {
        min: [x.0, y.0, z.0],
        max: [x.1, y.1, z.1],
    }
}

/// The right-side twin of a left-side limit: mirroring across the sagittal plane (x ↦ −x)
/// keeps rotations about x and negates those about y and z.
const fn mirror(l: JointLimit) -> JointLimit {
    JointLimit {
        min: [l.min[0], -l.max[1], -l.max[2]],
        max: [l.max[0], -l.min[1], -l.min[2]],
    }
}

// Left-side limits; signs in SMPL axes (x left, y up, z forward), relative to the default
// model's A-pose rest pose.
/// Hip: flexion (leg forward) is −x, abduction (leg outwards) +z, twist ±y.
const L_HIP: JointLimit = lim((-1.5, 0.4), (-0.6, 0.6), (-0.3, 0.8));
/// Knee: flexion only (foot backwards is +x), a little play in y and z.
const L_KNEE: JointLimit = lim((0.0, 2.0), (-0.2, 0.2), (-0.1, 0.1));
/// Ankle: plantarflexion (toes down) +x, inversion/eversion ±z.
const L_ANKLE: JointLimit = lim((-0.35, 0.7), (-0.3, 0.3), (-0.3, 0.3));
/// Toes: mostly bending up (−x).
const L_FOOT: JointLimit = lim((-0.5, 0.3), (-0.1, 0.1), (-0.1, 0.1));
/// Collar bone: shrug (+z) and protraction (±y).
const L_COLLAR: JointLimit = lim((-0.2, 0.2), (-0.3, 0.3), (-0.2, 0.4));
/// Shoulder, from the A-pose (arm 45° down): raise +z, swing forwards −y, twist ±x.
const L_SHOULDER: JointLimit = lim((-0.8, 0.8), (-1.0, 0.6), (-0.6, 1.2));
/// Elbow (bent forearm in the rest pose): flexion −y, with twist and carrying-angle play.
const L_ELBOW: JointLimit = lim((-0.5, 0.5), (-1.2, 0.4), (-0.5, 0.5));
/// Wrist: flexion/extension and deviation.
const L_WRIST: JointLimit = lim((-0.6, 0.6), (-0.3, 0.3), (-0.6, 0.6));
/// Hand (fingers as one segment).
const L_HAND: JointLimit = lim((-0.3, 0.3), (-0.3, 0.3), (-0.3, 0.3));
/// Each spine segment: bending forwards +x, twist ±y, side bend ±z.
const SPINE: JointLimit = lim((-0.4, 0.6), (-0.4, 0.4), (-0.3, 0.3));

/// Limits of the 24 SMPL joints in SMPL order. The root's "limit" is a modest global
/// orientation (turning ±0.5 rad, tilting ±0.3 rad) so that samples stay upright.
pub const LIMITS: [JointLimit; NUM_JOINTS] = [
    lim((-0.3, 0.3), (-0.5, 0.5), (-0.3, 0.3)), // pelvis (global orientation)
    L_HIP,
    mirror(L_HIP),
    SPINE, // spine1
    L_KNEE,
    mirror(L_KNEE),
    SPINE, // spine2
    L_ANKLE,
    mirror(L_ANKLE),
    SPINE, // spine3
    L_FOOT,
    mirror(L_FOOT),
    lim((-0.5, 0.6), (-0.6, 0.6), (-0.4, 0.4)), // neck
    L_COLLAR,
    mirror(L_COLLAR),
    lim((-0.4, 0.4), (-0.6, 0.6), (-0.3, 0.3)), // head
    L_SHOULDER,
    mirror(L_SHOULDER),
    L_ELBOW,
    mirror(L_ELBOW),
    L_WRIST,
    mirror(L_WRIST),
    L_HAND,
    mirror(L_HAND),
];

/// Draws poses: every joint angle uniform in its limit interval scaled by `scale` towards the
/// rest pose (scale 1 = the full limits, 0 = always the rest pose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSampler {
    /// Each joint's limits, in SMPL joint order.
    pub limits: [JointLimit; NUM_JOINTS],
    /// Factor on both bounds of every limit: 1 the full limits, 0 the rest pose.
    pub scale: f64,
}

impl Default for PoseSampler {
    /// The full [`LIMITS`].
    fn default() -> Self {
        PoseSampler {
            limits: LIMITS,
            scale: 1.0,
        }
    }
}

impl PoseSampler {
    /// One pose: 3·24 axis-angle values, root first (the layout of `Model::forward`).
    pub fn sample(&self, rng: &mut SplitMix64) -> Vec<f64> {
        self.limits
            .iter()
            .flat_map(|l| {
                let euler: [f64; 3] = core::array::from_fn(|i| {
                    let (lo, hi) = (self.scale * l.min[i], self.scale * l.max[i]);
                    lo + (hi - lo) * rng.uniform()
                });
                euler_xyz_to_axis_angle(euler)
            })
            .collect()
    }

    /// `n` poses from one generator.
    pub fn sample_many(&self, n: usize, rng: &mut SplitMix64) -> Vec<Vec<f64>> {
        (0..n).map(|_| self.sample(rng)).collect()
    }
}

/// Axis-angle vector of Rx(a) Ry(b) Rz(c), through the quaternion qx ⊗ qy ⊗ qz (angle ≤ π).
pub fn euler_xyz_to_axis_angle([a, b, c]: [f64; 3]) -> [f64; 3] {
    let about = |axis: usize, angle: f64| {
        let (s, c) = (0.5 * angle).sin_cos();
        let mut q = [c, 0.0, 0.0, 0.0];
        q[1 + axis] = s;
        q
    };
    let q = quat_mul(&quat_mul(&about(0, a), &about(1, b)), &about(2, c));
    quat_to_axis_angle(&q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bodykit_smpl::kinematics::rodrigues;
    use glam::{DMat3, DVec3};

    /// (a, b, c) of R = Rx(a) Ry(b) Rz(c): R₀₂ = sin b, R₁₂ = −sin a cos b, R₂₂ = cos a cos b,
    /// R₀₁ = −cos b sin c, R₀₀ = cos b cos c (R_rc = `r.col(c)[r]`).
    fn euler_of(r: &DMat3) -> [f64; 3] {
        let at = |row: usize, col: usize| r.col(col)[row];
        [
            (-at(1, 2)).atan2(at(2, 2)),
            at(0, 2).clamp(-1.0, 1.0).asin(),
            (-at(0, 1)).atan2(at(0, 0)),
        ]
    }

    #[test]
    fn axis_angle_reproduces_the_euler_rotation() {
        for e in [
            [0.3, -0.7, 1.1],
            [-1.5, 0.2, 0.8],
            [2.0, 0.1, -0.1],
            [0.0; 3],
        ] {
            let want = DMat3::from_rotation_x(e[0])
                * DMat3::from_rotation_y(e[1])
                * DMat3::from_rotation_z(e[2]);
            let got = rodrigues(DVec3::from(euler_xyz_to_axis_angle(e)));
            assert!(got.abs_diff_eq(want, 1e-12), "{e:?}: {got:?} vs {want:?}");
        }
    }

    #[test]
    fn samples_respect_the_limits() {
        let sampler = PoseSampler::default();
        let mut rng = SplitMix64::new(7);
        for pose in sampler.sample_many(500, &mut rng) {
            assert_eq!(pose.len(), 3 * NUM_JOINTS);
            for (j, l) in LIMITS.iter().enumerate() {
                let e = euler_of(&rodrigues(DVec3::from_slice(&pose[3 * j..])));
                for (i, (&x, (&lo, &hi))) in e.iter().zip(l.min.iter().zip(&l.max)).enumerate() {
                    assert!(
                        x >= lo - 1e-9 && x <= hi + 1e-9,
                        "joint {j} axis {i}: {x} outside [{lo}, {hi}]"
                    );
                }
            }
        }
    }

    #[test]
    fn limits_are_boxes_with_unique_euler_angles_and_mirrored_sides() {
        for l in &LIMITS {
            for i in 0..3 {
                assert!(l.min[i] <= 0.0 && 0.0 <= l.max[i], "rest pose inside {l:?}");
            }
            assert!(
                l.min[1] > -core::f64::consts::FRAC_PI_2 && l.max[1] < core::f64::consts::FRAC_PI_2
            );
        }
        // SMPL order pairs each left joint with the right one after it.
        for left in [1, 4, 7, 10, 13, 16, 18, 20, 22] {
            assert_eq!(LIMITS[left + 1], mirror(LIMITS[left]));
            assert_eq!(mirror(LIMITS[left + 1]), LIMITS[left]);
        }
    }

    #[test]
    fn sampling_is_deterministic_and_scaled() {
        let sampler = PoseSampler::default();
        let a = sampler.sample_many(3, &mut SplitMix64::new(42));
        let b = sampler.sample_many(3, &mut SplitMix64::new(42));
        let c = sampler.sample_many(3, &mut SplitMix64::new(43));
        assert_eq!(a, b);
        assert_ne!(a, c);
        let rest = PoseSampler {
            scale: 0.0,
            ..sampler
        };
        assert!(rest
            .sample(&mut SplitMix64::new(1))
            .iter()
            .all(|&x| x == 0.0));
    }
}
