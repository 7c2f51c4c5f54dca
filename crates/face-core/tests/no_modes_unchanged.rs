//! A model without shape modes adapts exactly as before the identity prior
//! existed: the bits of every output vertex are hashed and compared with the
//! hashes recorded from the code of that time (commit db1df87).
// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::path::Path;

use face_core::adapt::{AdaptOptions, Stage, adapt_with};
use face_core::io::output::shipped_head;
use face_core::io::views::read_views;
use face_core::prior::PriorOptions;

/// FNV-1a over the bits of every coordinate.
fn hash(points: &[nalgebra::Point3<f64>]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in points {
        for c in p.coords.iter() {
            for b in c.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    h
}

#[test]
fn without_modes_the_result_is_bit_for_bit_the_old_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let views = read_views(&root.join("assets/examples/person-1/views.json")).unwrap();
    let with_modes = shipped_head().unwrap().model;
    assert!(
        with_modes.modes().is_some(),
        "the shipped head has its prior"
    );
    let without = with_modes.clone().without_modes();
    let off = PriorOptions {
        enabled: false,
        ..Default::default()
    };
    const RIGID: u64 = 0x5ebc_604d_7464_ce87;
    for (stage, spline, want) in [
        (Stage::Rigid, false, RIGID),
        (Stage::Prior, false, RIGID),
        (Stage::Full, false, 0x3588_db69_f91d_4d4e),
        (Stage::Full, true, 0x4597_d9e1_dafe_9529),
    ] {
        for (model, prior) in [(&without, PriorOptions::default()), (&with_modes, off)] {
            let options = AdaptOptions {
                stage,
                spline,
                prior,
                ..Default::default()
            };
            let a = adapt_with(model, &views.views().unwrap(), &options).unwrap();
            assert_eq!(hash(&a.rigid_vertices), RIGID, "{stage:?} rigid mesh");
            assert_eq!(hash(&a.vertices), want, "{stage:?} spline {spline}");
            assert!(a.prior.is_none());
        }
    }
}
