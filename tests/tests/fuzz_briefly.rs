//! Every parser fuzzed briefly (`scripts/fuzz.sh` runs the same for long):
//! no input panics, none takes long.
use std::time::{Duration, Instant};

use faceadapt_tests::fuzz::{PARSERS, fuzz};

#[test]
fn no_mutated_input_panics_or_hangs_any_parser() {
    for p in PARSERS {
        let t = Instant::now();
        let f = fuzz(p, 7, Duration::from_secs(20), 3000);
        f.assert_clean(p);
        eprintln!("{}", f.row(p, t.elapsed().as_secs_f64()));
    }
}
