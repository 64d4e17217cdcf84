//! The ROM with finite-element modes (`rom.mode_source = "fe"`, issue 4 item 4).

use flapfsi::app::paper::PAPER_CASES;
use flapfsi::case::{Case, Override};
use flapfsi::rom::integrate::Record;
use flapfsi::rom::model::DbetModel;
use flapfsi::rom;
use std::path::Path;

fn case(sets: &[&str]) -> Case {
    let ov: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    Case::from_str_with(PAPER_CASES[2].1, "paper", Path::new("."), &ov).unwrap()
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
