//! `cargo bench --bench rom`: the ROM benchmarks of `flapfsi bench` (figures printed, not asserted).
/// On a worker of the global pool, as the command line runs (`flapfsi::numeric::on_worker`).
fn main() -> anyhow::Result<()> {
    flapfsi::numeric::on_worker(bench)
}

fn bench() -> anyhow::Result<()> {
    for f in flapfsi::app::bench::all()? {
        println!("{:<60} {:>12.3} {:<3} {}", f.name, f.value, f.unit, f.note);
    }
    Ok(())
}
