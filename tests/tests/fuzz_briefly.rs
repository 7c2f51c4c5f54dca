//! Every parser fuzzed briefly (`scripts/fuzz.sh` runs the same for long):
//! no input panics, none takes long.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::time::Duration;

use faceadapt_tests::fuzz::{PARSERS, fuzz};

#[test]
fn no_mutated_input_panics_or_hangs_any_parser() {
    for p in PARSERS {
        let f = fuzz(p, 7, Duration::from_secs(20), 3000);
        let shown: Vec<String> = f
            .panics
            .iter()
            .take(3)
            .map(|(input, m)| {
                format!(
                    "{m}: {:?}",
                    String::from_utf8_lossy(&input[..input.len().min(300)])
                )
            })
            .collect();
        assert!(
            f.panics.is_empty(),
            "{p}: {} panics, e.g. {shown:#?}",
            f.panics.len()
        );
        assert!(
            f.slowest < Duration::from_secs(2),
            "{p}: an input took {:?}",
            f.slowest
        );
        assert!(
            f.error_kinds > 3,
            "{p}: the mutations reach few errors ({})",
            f.error_kinds
        );
        eprintln!(
            "{p}: {} inputs, {} accepted, {} kinds of error, slowest {:?}",
            f.runs, f.accepted, f.error_kinds, f.slowest
        );
    }
}
