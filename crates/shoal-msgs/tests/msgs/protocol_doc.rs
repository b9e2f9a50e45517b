//! docs/protocol.md says what the code does: every JSON example in it is a valid message whose
//! canonical encoding it shows, every example of `shoal_msgs::examples` appears in it, and its
//! Python snippets compile.

use std::process::Command;

use shoal_msgs::{Kind, examples};

fn doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/protocol.md");
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn blocks<'a>(doc: &'a str, lang: &str) -> Vec<&'a str> {
    let fence = format!("```{lang}\n");
    doc.split(fence.as_str())
        .skip(1)
        .map(|rest| rest.split("```").next().unwrap_or(""))
        .collect()
}

#[test]
fn every_json_example_is_a_canonical_message() {
    let doc = doc();
    let mut messages = 0;
    for block in blocks(&doc, "json") {
        let value: serde_json::Value =
            serde_json::from_str(block).unwrap_or_else(|e| panic!("not JSON ({e}):\n{block}"));
        let Some(kind) = value.get("kind") else {
            continue; // a bare reference or body fragment
        };
        let kind: Kind = serde_json::from_value(kind.clone()).unwrap();
        let again = crate::common::decode_reencode(kind, block.as_bytes())
            .unwrap_or_else(|e| panic!("{e}:\n{block}"));
        let again: serde_json::Value = serde_json::from_slice(&again).unwrap();
        assert_eq!(
            again, value,
            "the document shows a non-canonical form:\n{block}"
        );
        messages += 1;
    }
    assert!(
        messages >= examples::all().len(),
        "only {messages} messages in the document"
    );
}

#[test]
fn every_example_is_in_the_document() {
    let doc = doc();
    let shown: Vec<serde_json::Value> = blocks(&doc, "json")
        .into_iter()
        .filter_map(|b| serde_json::from_str(b).ok())
        .collect();
    for e in examples::all() {
        let value: serde_json::Value = serde_json::from_slice(&e.bytes).unwrap();
        assert!(
            shown.contains(&value),
            "example `{}` is not in docs/protocol.md (regenerate with `cargo run -p shoal-msgs --example print_examples`)",
            e.name
        );
        let key = format!("`{}`", e.key);
        assert!(
            doc.contains(&key),
            "key {key} of `{}` is not in the document",
            e.name
        );
    }
}

#[test]
fn python_snippets_compile() {
    let doc = doc();
    let snippets = blocks(&doc, "python");
    assert!(!snippets.is_empty());
    for s in snippets {
        let out = Command::new("python3")
            .args([
                "-c",
                "import sys; compile(sys.stdin.read(), 'protocol.md', 'exec')",
            ])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .and_then(|mut c| {
                use std::io::Write;
                c.stdin.take().unwrap().write_all(s.as_bytes())?;
                c.wait_with_output()
            })
            .expect("python3 must be installed for this test");
        assert!(
            out.status.success(),
            "{}\n{s}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
