//! The project's feature vocabulary, `assets/vocabulary.toml`: the names a
//! model definition and a views file may use, each with its side.
use std::sync::OnceLock;

use serde::Deserialize;

/// The vocabulary's text, embedded.
pub use faceadapt_assets::VOCABULARY;

/// One feature of the vocabulary.
#[derive(Clone, Debug, Deserialize)]
pub struct Entry {
    /// The feature's name.
    pub name: String,
    /// `mid`, `r` or `l`.
    pub side: String,
    /// 0-based iBUG-68 index, where the feature is one of those points.
    pub ibug68: Option<usize>,
}

#[derive(Deserialize)]
struct File {
    feature: Vec<Entry>,
}

/// The vocabulary's features, parsed once.
pub fn entries() -> &'static [Entry] {
    static ENTRIES: OnceLock<Vec<Entry>> = OnceLock::new();
    ENTRIES.get_or_init(|| {
        toml::from_str::<File>(VOCABULARY)
            .map(|f| f.feature)
            .unwrap_or_default()
    })
}

/// The feature called `name`.
pub fn entry(name: &str) -> Option<&'static Entry> {
    entries().iter().find(|e| e.name == name)
}

/// The vocabulary's name nearest to `name` in edits, if it is near (a
/// misspelling rather than another word).
pub fn nearest(name: &str) -> Option<&'static str> {
    entries()
        .iter()
        .map(|e| (edits(&e.name, name), e.name.as_str()))
        .min()
        .filter(|&(d, n)| d <= 2.max(n.len() / 4))
        .map(|(_, n)| n)
}

/// Levenshtein distance, on characters.
fn edits(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().take(256).collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (diag + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_suggests_the_nearest_name() {
        assert!(entries().len() > 30);
        assert_eq!(entry("eye_r_outer").map(|e| e.side.as_str()), Some("r"));
        assert_eq!(nearest("nose_tipp"), Some("nose_tip"));
        assert_eq!(nearest("eye_r_outter"), Some("eye_r_outer"));
        assert_eq!(nearest("elbow"), None);
    }
}
