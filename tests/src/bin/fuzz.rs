//! `fuzz [PARSER|all] [SECONDS] [SEED]`: fuzzes faceadapt's parsers
//! (`faceadapt_tests::fuzz`) and prints a table row per parser; an input
//! that panics is saved under `target/fuzz-crashes/` and the exit is 1.
//! `fuzz replay PARSER FILE` runs one saved input, panicking as it would.
use std::process::ExitCode;
use std::time::Duration;

use faceadapt_tests::fuzz::{PARSERS, fuzz};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [cmd, parser, file] = &args[..]
        && cmd == "replay"
    {
        let input = std::fs::read(file).unwrap_or_default();
        let mut message = String::new();
        let parse = |i: &[u8]| faceadapt_tests::fuzz::parse(parser, i);
        let accepted = faceadapt_tests::fuzz::try_parse(&parse, &input, &mut message);
        println!("{accepted:?} {message}");
        return ExitCode::SUCCESS;
    }
    let which = args.first().map_or("all", String::as_str);
    let seconds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let parsers: Vec<&str> = match which {
        "all" => PARSERS.to_vec(),
        p if PARSERS.contains(&p) => vec![p],
        p => {
            eprintln!("unknown parser {p:?}: one of {PARSERS:?} or all");
            return ExitCode::from(2);
        }
    };
    let mut failed = false;
    for p in parsers {
        let f = fuzz(p, seed, Duration::from_secs(seconds), u64::MAX);
        println!("{}", f.row(p, seconds as f64));
        let dir = faceadapt_tests::root().join("target/fuzz-crashes");
        for (k, (input, message)) in f.panics.iter().enumerate().take(20) {
            let _ = std::fs::create_dir_all(&dir);
            let file = dir.join(format!("{p}-{seed}-{k}"));
            let _ = std::fs::write(&file, input);
            eprintln!("{p}: panic {message:?} on {}", file.display());
            failed = true;
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
