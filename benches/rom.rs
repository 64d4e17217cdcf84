//! `cargo bench --bench rom`: the ROM benchmarks of `flapfsi bench` (figures printed, not asserted).
fn main() -> anyhow::Result<()> {
    for f in flapfsi::app::bench::all()? {
        println!("{:<60} {:>12.3} {:<3} {}", f.name, f.value, f.unit, f.note);
    }
    Ok(())
}
