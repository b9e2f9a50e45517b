//! The integration tests of `shoal-msgs`, in one binary (one link of its dependencies instead of
//! one per file).

mod common;
mod garbage;
mod protocol_doc;
mod python_json;
mod roundtrip;
