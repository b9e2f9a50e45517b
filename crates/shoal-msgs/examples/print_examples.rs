//! Prints every example message with its key, pretty-printed, as docs/protocol.md shows them:
//!
//! cargo run -p shoal-msgs --example print_examples

fn main() {
    for e in shoal_msgs::examples::all() {
        let value: serde_json::Value = serde_json::from_slice(&e.bytes).expect("examples are JSON");
        println!("### {} on `{}`\n", e.name, e.key);
        println!(
            "```json\n{}\n```\n",
            serde_json::to_string_pretty(&value).expect("prints")
        );
        println!(
            "wire ({} bytes): {}\n",
            e.bytes.len(),
            String::from_utf8_lossy(&e.bytes)
        );
    }
}
