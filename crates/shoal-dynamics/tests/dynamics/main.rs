//! The integration tests of `shoal-dynamics`, in one binary (one link of its dependencies instead of
//! one per file).

mod fossen_reference;
