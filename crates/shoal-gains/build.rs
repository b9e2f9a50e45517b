//! clarabel's SDP support calls BLAS and LAPACK (through the `blas` and `lapack` FFI crates):
//! link the system's OpenBLAS, which carries both (Debian's `libopenblas-dev`, installed by
//! `cargo xtask setup`). `SHOAL_BLAS_LIB` names another library (e.g. `blis`, `mkl_rt`).
fn main() {
    println!("cargo:rerun-if-env-changed=SHOAL_BLAS_LIB");
    let lib = std::env::var("SHOAL_BLAS_LIB").unwrap_or_else(|_| "openblas".into());
    println!("cargo:rustc-link-lib=dylib={lib}");
}
