//! The scene format's document states the range of every number exactly as the validator
//! enforces it: docs/scene-format.md's range table is `mappa::scene::ranges::FIELD_RANGES`.
//! `BLESS=1` rewrites the table from the code.

use mappa::scene::ranges::{DEFAULT_LIMIT, doc_table};

const BEGIN: &str = "<!-- ranges:begin -->\n";
const END: &str = "<!-- ranges:end -->";

#[test]
fn the_documented_ranges_are_the_enforced_ranges() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scene-format.md");
    let doc = std::fs::read_to_string(path).unwrap();
    let start = doc.find(BEGIN).expect("the range table's begin mark") + BEGIN.len();
    let end = doc[start..].find(END).expect("the range table's end mark") + start;
    let expected = doc_table();
    if std::env::var_os("BLESS").is_some() {
        let blessed = format!("{}{expected}{}", &doc[..start], &doc[end..]);
        std::fs::write(path, blessed).unwrap();
        return;
    }
    assert_eq!(
        doc[start..end],
        expected,
        "docs/scene-format.md's range table differs from FIELD_RANGES (BLESS=1 rewrites it)"
    );
    assert!(
        doc.contains(&format!("magnitude at most {DEFAULT_LIMIT:e}")),
        "the document states the limit of unlisted numbers"
    );
}
