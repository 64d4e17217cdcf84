//! Profiling driver: integrates the paper's 10 Hz case for many beats (used with callgrind).
fn main() -> anyhow::Result<()> {
    let sets: Vec<flapfsi::case::Override> = std::env::args().skip(1).map(|s| flapfsi::case::Override::parse(&s)).collect::<Result<_, _>>()?;
    let case = flapfsi::case::Case::from_str_with(flapfsi::app::paper::PAPER_CASES[2].1, "p", std::path::Path::new("."), &sets)?;
    let model = flapfsi::rom::model::DbetModel::from_case(&case)?;
    let mut opt = flapfsi::rom::run_options(&case, flapfsi::rom::integrate::Record::Tip);
    opt.beats = 200;
    opt.auto_extend = false;
    let t0 = std::time::Instant::now();
    let tr = flapfsi::rom::integrate::simulate(&model, &opt)?;
    println!("{:.3} us per beat, last w {:e}", 1e6 * t0.elapsed().as_secs_f64() / 200.0, tr.tip.w_tip.last().unwrap());
    Ok(())
}
