//! Runs the gas benchmark (prints only; ignored by default):
//! `cargo test --release --test gas_bench -- --ignored --nocapture`

#[test]
#[ignore]
fn gas_bench() {
    hotbed::gas::bench::bench(200, true);
}
