//! Golden outputs: the example people's heads as the CLI writes them
//! (GLB, metres), against the vertices recorded in `tests/golden/`. A
//! change that moves any vertex by more than 0.01 mm fails here; a
//! deliberate one is recorded with `UPDATE_GOLDEN=1 cargo test -p
//! face-cli --test golden`.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use face_core::io::definition::read_mesh;
use faceadapt_tests::{Scratch, root, stderr};

/// Largest allowed vertex difference, metres.
const TOLERANCE_M: f64 = 1e-5;

fn check(example: &str) {
    let s = Scratch::new(&format!("golden-{example}"));
    let views = root().join(format!("assets/examples/{example}/views.json"));
    let o = s.run(&[
        "adapt",
        "--views",
        views.to_str().unwrap(),
        "--out",
        "head.glb",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let positions = read_mesh(&s.join("head.glb")).unwrap().positions;
    let golden = root().join(format!("tests/golden/{example}.f32"));
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        let bytes: Vec<u8> = positions
            .iter()
            .flat_map(|p| p.coords.iter().map(|&c| c as f32))
            .flat_map(f32::to_le_bytes)
            .collect();
        std::fs::write(&golden, bytes).unwrap();
        return;
    }
    let bytes = std::fs::read(&golden)
        .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDEN=1 records it)", golden.display()));
    let want: Vec<f64> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64)
        .collect();
    assert_eq!(want.len(), 3 * positions.len(), "{example}: vertex count");
    let (worst, at) = positions
        .iter()
        .zip(want.chunks_exact(3))
        .map(|(p, w)| (p.x - w[0]).hypot(p.y - w[1]).hypot(p.z - w[2]))
        .enumerate()
        .map(|(i, d)| (d, i))
        .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
    assert!(
        worst <= TOLERANCE_M,
        "{example}: vertex {at} moved {:.4} mm from the golden head",
        worst * 1e3
    );
}

#[test]
fn the_paper_rig_example_is_the_golden_head() {
    check("person-1");
}

#[test]
fn the_phone_example_is_the_golden_head() {
    check("phone-1");
}
