//! The ROM with finite-element modes (`rom.mode_source = "fe"`, issue 4 item 4).

use flapfsi::app::paper::PAPER_CASES;
use flapfsi::case::{Case, Override};
use flapfsi::rom::integrate::Record;
use flapfsi::rom::model::{DbetModel, ModeShapes};
use flapfsi::rom;
use std::path::Path;

fn case(sets: &[&str]) -> Case {
    let ov: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    Case::from_str_with(PAPER_CASES[2].1, "paper", Path::new("."), &ov).unwrap()
}

fn fe_case(sets: &[&str]) -> Case {
    let mut v = vec!["rom.mode_source=\"fe\""];
    v.extend_from_slice(sets);
    case(&v)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The FE modes of the paper wing's rectangular [20, 8, 1] mesh against the closed-form
/// Euler–Bernoulli cantilever (Blevins 1979, Table 8-1; the beam ROM's integrals, themselves checked in
/// `rom::integrals`). Tolerances from the converged differences of the plate from the beam
/// (validation/rom_fe.md, meshes up to [80, 32, 1]): the plate's first bending mode is the beam's to
/// 0.15% in lambda, Gamma, Psi, tau and mu (tolerance 0.5%); its mid-chord tip value is 0.4% and its
/// Southwell coefficient 0.6% above the beam's (anticlastic curvature; tolerance 1%). Sigma = I and
/// kappa = 0 to 1e-6 (a bending mode has no x motion, and its y motion is odd through the
/// thickness), mu = (m_a / m) delta for a uniform chord, and M-orthonormality to 1e-9.
#[test]
fn fe_modes_of_the_rectangular_wing_reproduce_the_beam_integrals() {
    let sets = ["rom.modes=3", "rom.time_step=5e-4", "hf.elements=[20, 8, 1]"];
    let beam = DbetModel::from_case(&case(&sets)).unwrap();
    let fe = DbetModel::from_case(&fe_case(&sets)).unwrap();
    let (b, f) = (&beam.integrals, &fe.integrals);
    for (name, x, y, tol) in [
        ("lambda", f.lambda[0], b.lambda[0], 5e-3),
        ("gamma", f.gamma[0], b.gamma[0], 5e-3),
        ("psi", f.psi[0], b.psi[0], 5e-3),
        ("tau", f.tau[0], b.tau[0], 5e-3),
        ("mu", f.mu[0], b.mu[0], 5e-3),
        ("tip", f.tip[0], b.tip[0], 1e-2),
        ("southwell", f.southwell[0], b.southwell[0], 1e-2),
        ("rotary inertia", f.rotary_inertia, b.rotary_inertia, 1e-4),
    ] {
        assert!(rel(x, y) < tol, "{name}: FE {x} vs beam {y}");
    }
    let ModeShapes::Fe(m) = &fe.shapes else { panic!("fe model without FE modes") };
    let n = fe.n;
    for k in 0..n {
        for j in 0..n {
            let d = if j == k { 1.0 } else { 0.0 };
            assert!((f.mass_gram[k * n + j] - d).abs() < 1e-9, "gram ({k},{j})");
        }
        assert!(m.kappa[k].abs() < 1e-6 * f.lambda[0].abs(), "kappa {k}");
    }
    assert!((m.softening[0] - 1.0).abs() < 1e-6);
    let ma_m = std::f64::consts::PI * 1.25 * 0.02 * 0.02 / 4.0 / (1200.0 * 0.02 * 1.7e-4);
    assert!(rel(f.mu[0], ma_m) < 1e-3, "mu_11 {} vs m_a/m {ma_m}", f.mu[0]);
    // the second FE mode of this plate is torsion: no rigid-body forcing, pitch-only added mass
    assert_eq!(m.classes[1], flapfsi::fem::modal::ModeClass::Torsion);
    assert!(f.lambda[1].abs() < 1e-6 * f.lambda[0].abs() && f.mu[n + 1] < 0.5 * f.mu[0]);
}

/// ROM-fe against ROM-beam on the paper's 10 Hz case in air (drag and added mass on, one mode). The
/// FE plate [40, 16, 1] is stiffer than the beam with the same E (f1 30.9 vs 30.2 Hz at 9.085 GPa,
/// validation/rom_fe.md), so the beam is given the E that matches the FE f1; then the two models
/// differ only by the plate-vs-beam mode-shape integrals above (<= 0.6%) and the drag's sign changes
/// resolved per surface point instead of by root finding: tolerance 1% on peak and H1.
#[test]
fn fe_rom_matches_the_beam_rom_on_the_paper_case_in_air() {
    let fe = rom::run(&fe_case(&[]), Record::Tip).unwrap();
    let f_fe = fe.model.natural_frequencies_hz()[0];
    let e_beam = 9.5e9;
    let f_beam = DbetModel::from_case(&case(&[])).unwrap().natural_frequencies_hz()[0];
    let matched = e_beam * (f_fe / f_beam).powi(2);
    let beam = rom::run(&case(&[&format!("rom.youngs_modulus={matched}")]), Record::Tip).unwrap();
    assert!(rel(beam.model.natural_frequencies_hz()[0], f_fe) < 1e-9);
    let plain = rom::run(&case(&[]), Record::Tip).unwrap();
    println!(
        "in air: ROM-fe f1 {f_fe:.3} Hz peak {:.5e} H1 {:.5e}; ROM-beam (E {matched:.4e}) peak {:.5e} H1 {:.5e}; ROM-beam (E 9.5e9, f1 {f_beam:.3}) peak {:.5e} H1 {:.5e}",
        fe.tip.peak_m, fe.tip.harmonics_m[0], beam.tip.peak_m, beam.tip.harmonics_m[0], plain.tip.peak_m, plain.tip.harmonics_m[0]
    );
    assert!(rel(fe.tip.peak_m, beam.tip.peak_m) < 1e-2, "peak FE {} beam {}", fe.tip.peak_m, beam.tip.peak_m);
    assert!(rel(fe.tip.harmonics_m[0], beam.tip.harmonics_m[0]) < 1e-2, "H1 FE {} beam {}", fe.tip.harmonics_m[0], beam.tip.harmonics_m[0]);
    assert!(fe.tip.steady && beam.tip.steady);
}

/// Issue 4's check: in vacuo at 0.01 rad the FE time-domain model (`flapfsi hf`, HHT(-0.05), 1 ms) and
/// the ROM with the FE modes of the SAME mesh agree within 2% in H1 and peak. Coarse [6, 2, 1] mesh
/// (2 s of FE) with two modes (the third, at 502 Hz, is not resolved at 1 ms), zeta = 0.05, six beats
/// from the rigid-motion start. Measured: H1 0.07% apart (HHT's period error and dissipation at
/// omega dt = 0.2), peak 1.6% — the FE's third harmonic, which grows as A^3 (a geometric
/// nonlinearity already at W_tip/h = 0.37, resonant at 3 f ~ f1; validation/rom_fe.md), so at 0.001 rad
/// the peaks agree to 0.05%. Tolerances: 0.5% on H1, the 2% on the peak.
#[test]
fn fe_rom_matches_fe_dynamics_in_vacuo_at_small_amplitude() {
    let c = vacuum_case("[6, 2, 1]", 0.01, &["rom.modes=2"]);
    let fe = flapfsi::app::hf_cmd::run(&c, &tmp_out("small"), None).unwrap();
    let r = rom::run(&c, Record::Tip).unwrap();
    assert!(rel(r.model.natural_frequencies_hz()[0], fe.natural_frequencies_hz[0]) < 1e-9);
    assert!(rel(fe.tip.harmonics_m[0], r.tip.harmonics_m[0]) < 5e-3, "H1 FE {} ROM {}", fe.tip.harmonics_m[0], r.tip.harmonics_m[0]);
    assert!(rel(fe.tip.peak_m, r.tip.peak_m) < 2e-2, "peak FE {} ROM {}", fe.tip.peak_m, r.tip.peak_m);
}

/// The tapered wing `meshes/tapered_wing_40x16x2.inp` (chord 2.667 cm at the root to 1.333 cm at the
/// tip over 5 cm) runs with FE modes: its upper-face quadrature has the trapezoid's area
/// (c_r + c_t) L / 2 = 1e-3 m^2 and its strips the linear chord and the span L (exact for the
/// bilinear faces: 1e-12), and the ROM reaches a periodic response in air. Sensible: the taper moves
/// mass inboard, so f1 rises above the rectangular wing's of the same area and E (30.9 Hz on
/// [40, 16, 1]) and the rigid-body forcing lambda_1 falls below it; the tip deflection falls with both.
#[test]
fn tapered_wing_runs_with_fe_modes() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/tapered_wing_40x16x2.inp");
    let tap = rom::run(&fe_case(&[&format!("hf.mesh=\"{mesh}\""), "rom.youngs_modulus=9.085e9"]), Record::Tip).unwrap();
    let rect = rom::run(&fe_case(&["rom.youngs_modulus=9.085e9"]), Record::Tip).unwrap();
    let ModeShapes::Fe(m) = &tap.model.shapes else { panic!() };
    let area: f64 = m.surface.area.iter().sum();
    assert!(rel(area, 1e-3) < 1e-12, "area {area}");
    let span: f64 = m.surface.strips.iter().map(|s| s.dy).sum();
    assert!(rel(span, 0.05) < 1e-12, "span {span}");
    for s in &m.surface.strips {
        let want = 0.08 / 3.0 - (0.04 / 3.0) * s.r / 0.05;
        assert!((s.chord - want).abs() < 1e-12, "chord at r = {}: {} vs {want}", s.r, s.chord);
    }
    let (ft, fr) = (tap.model.natural_frequencies_hz()[0], rect.model.natural_frequencies_hz()[0]);
    println!(
        "tapered: f1 {ft:.3} Hz, lambda {:.4e}, peak {:.5e} H1 {:.5e}; rectangular: f1 {fr:.3} Hz, lambda {:.4e}, peak {:.5e} H1 {:.5e}; classes {:?}",
        tap.model.integrals.lambda[0], tap.tip.peak_m, tap.tip.harmonics_m[0], rect.model.integrals.lambda[0], rect.tip.peak_m, rect.tip.harmonics_m[0], m.classes
    );
    assert!(ft > fr, "f1 tapered {ft} rect {fr}");
    assert!(tap.model.integrals.lambda[0] < rect.model.integrals.lambda[0]);
    assert!(tap.tip.steady && tap.tip.peak_m > 0.0 && tap.tip.peak_m < rect.tip.peak_m, "peak tapered {} rect {}", tap.tip.peak_m, rect.tip.peak_m);
}

/// An FE mode above the output step's Nyquist rate is refused with an error naming `rom.time_step`
/// (the case validation cannot know the FE frequencies, so the model build checks them).
#[test]
fn unresolved_fe_mode_is_a_clear_error() {
    let e = DbetModel::from_case(&fe_case(&["hf.elements=[6, 2, 1]", "rom.modes=3"])).unwrap_err().to_string();
    assert!(e.contains("rom.time_step") && e.contains("513.4 Hz"), "{e}");
}

#[test]
#[ignore]
fn probe_integrals() {
    let beam = DbetModel::from_case(&case(&["rom.modes=3", "rom.time_step=5e-4", "rom.youngs_modulus=9.085e9"])).unwrap();
    let p = |m: &DbetModel| {
        let i = &m.integrals;
        println!("f {:?}\n lambda {:?}\n gamma {:?}\n psi {:?}\n tau {:?}\n mu {:?}\n S {:?}\n tip {:?}\n I {:e}", m.natural_frequencies_hz(), i.lambda, i.gamma, i.psi, i.tau, i.mu, i.southwell, i.tip, i.rotary_inertia);
    };
    p(&beam);
    for el in ["[10,4,1]", "[20,8,1]", "[40,16,1]", "[80,32,1]"] {
        let t = std::time::Instant::now();
        let m = DbetModel::from_case(&case(&["rom.modes=3", "rom.time_step=5e-4", "rom.youngs_modulus=9.085e9", "rom.mode_source=\"fe\"", &format!("hf.elements={el}")])).unwrap();
        println!("{el}: {:.2} s", t.elapsed().as_secs_f64());
        p(&m);
        if let flapfsi::rom::model::ModeShapes::Fe(f) = &m.shapes { println!(" classes {:?} sigma {:?} kappa {:?} gyro {:e}", f.classes, f.softening, f.kappa, f.gyroscopic_max); }
    }
}

fn tmp_out(name: &str) -> flapfsi::post::output::OutputDir {
    let p = std::env::temp_dir().join(format!("flapfsi-romfe-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    flapfsi::post::output::OutputDir::create(&p).unwrap()
}

/// Vacuum comparison case: both models on the same mesh and E, rigid-motion start, zeta = 0.05.
fn vacuum_case(elements: &str, amplitude: f64, extra: &[&str]) -> Case {
    let mut sets = vec![
        "fluid.model=vacuum".to_string(),
        "fluid.density=0".to_string(),
        "rom.mode_source=\"fe\"".to_string(),
        "rom.youngs_modulus=9.085e9".to_string(),
        "wing.damping_ratio=0.05".to_string(),
        "run.beats=6".to_string(),
        "run.auto_extend=false".to_string(),
        "hf.checkpoint_interval=0".to_string(),
        "hf.output_interval=0.1".to_string(),
        format!("hf.elements={elements}"),
        format!("kinematics.amplitude={amplitude}"),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
    case(&refs)
}

#[test]
#[ignore]
fn probe_vacuum() {
    let el = std::env::var("EL").unwrap_or("[10,4,1]".into());
    let amps: Vec<f64> = std::env::var("AMPS").unwrap_or("0.01".into()).split(',').map(|s| s.parse().unwrap()).collect();
    let modes = std::env::var("MODES").unwrap_or("3".into());
    let extra = std::env::var("EXTRA").unwrap_or_default();
    let mut sets: Vec<String> = extra.split(';').filter(|s| !s.is_empty()).map(String::from).collect();
    sets.push(format!("rom.modes={modes}"));
    let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
    for a in amps {
        let c = vacuum_case(&el, a, &sets);
        let t = std::time::Instant::now();
        let fe = flapfsi::app::hf_cmd::run(&c, &tmp_out(&format!("p{a}")), None).unwrap();
        let tfe = t.elapsed().as_secs_f64();
        let r = rom::run(&c, Record::Tip).unwrap();
        let mut ss = sets.clone();
        ss.push("rom.centrifugal_stiffening=true");
        let cs = vacuum_case(&el, a, &ss);
        let rs = rom::run(&cs, Record::Tip).unwrap();
        println!("{el} A={a}: FE H1 {:.5e} peak {:.5e} H3 {:.3e} ({tfe:.1} s) | ROM-fe H1 {:.5e} peak {:.5e} H3 {:.3e} | +S H1 {:.5e} peak {:.5e} | FE/ROM H1 {:.4} peak {:.4}; FE/ROM+S H1 {:.4} peak {:.4}; f1 FE {:.3} ROM {:.3}",
            fe.tip.harmonics_m[0], fe.tip.peak_m, fe.tip.harmonics_m[2], r.tip.harmonics_m[0], r.tip.peak_m, r.tip.harmonics_m[2], rs.tip.harmonics_m[0], rs.tip.peak_m,
            fe.tip.harmonics_m[0] / r.tip.harmonics_m[0], fe.tip.peak_m / r.tip.peak_m, fe.tip.harmonics_m[0] / rs.tip.harmonics_m[0], fe.tip.peak_m / rs.tip.peak_m,
            fe.natural_frequencies_hz[0], r.model.natural_frequencies_hz()[0]);
    }
}

#[test]
#[ignore]
fn probe_history() {
    let el = std::env::var("EL").unwrap_or("[10,4,1]".into());
    let c = vacuum_case(&el, 0.01, &["rom.modes=3"]);
    let fe = flapfsi::app::hf_cmd::run(&c, &tmp_out("h"), None).unwrap();
    let r = rom::run(&c, Record::Tip).unwrap();
    let (a, b) = (&fe.history, &r.trajectory.tip);
    println!("FE change {:.3e} ROM change {:.3e}", fe.tip.steady_change, r.tip.steady_change);
    for i in (0..a.t.len().min(b.t.len())).step_by(5) {
        println!("{:.4} {:.5e} {:.5e} {:.3e}", a.t[i], a.w_tip[i], b.w_tip[i], a.w_tip[i] - b.w_tip[i]);
    }
}
