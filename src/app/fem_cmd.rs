//! `flapfsi modal CASE` and `flapfsi static CASE`: the finite-element wing on its own.

use crate::case::Case;
use crate::fem::{import, material::StVenantKirchhoff, mesh::Mesh, mesh::StructuredMesh, modal, statics, vtk};
use crate::post::output::OutputDir;
use crate::rom::beam::cantilever_frequency_hz;
use anyhow::{Context, Result};
use serde_json::json;
use std::time::Instant;

/// The case's mesh: the file named by `hf.mesh`, or the structured wing with `hf.elements`.
pub fn build_mesh(case: &Case) -> Result<Mesh> {
    if case.hf.mesh.is_empty() {
        let w = &case.wing;
        Ok(StructuredMesh::wing(w.length, w.chord, w.thickness, case.hf.elements)
            .with_context(|| format!("case {}: building the [{:?}] wing mesh", case.name, case.hf.elements))?)
    } else {
        let path = case.resolve_path(&case.hf.mesh);
        Ok(import::read_mesh(&path).with_context(|| format!("case {}: key `hf.mesh`", case.name))?)
    }
}

/// The case's structural material (the finite-element Young's modulus, `wing.youngs_modulus`).
pub fn material(case: &Case) -> Result<StVenantKirchhoff> {
    let w = &case.wing;
    Ok(StVenantKirchhoff::new(w.youngs_modulus, w.poisson_ratio, w.density)?)
}

fn mesh_summary(case: &Case, mesh: &Mesh) -> serde_json::Value {
    json!({
        "source": if case.hf.mesh.is_empty() { format!("structured {:?}", case.hf.elements) } else { case.hf.mesh.clone() },
        "nodes": mesh.n_nodes(),
        "elements": mesh.elements.len(),
        "dofs": mesh.n_dofs(),
        "volume_m3": mesh.volume(),
    })
}

/// Natural frequencies and mode shapes of the clamped wing; writes summary.json, modes.csv and VTK.
pub fn run_modal(case: &Case, n_modes: usize, out: &OutputDir) -> Result<modal::ModalResult> {
    let start = Instant::now();
    let mesh = build_mesh(case)?;
    let mat = material(case)?;
    let root = mesh.node_set("root").with_context(|| format!("case {}: the mesh has no root node set", case.name))?;
    let res = modal::solve(&mesh, &mat, root, n_modes).with_context(|| format!("case {}: modal analysis", case.name))?;
    let wall = start.elapsed().as_secs_f64();
    vtk::write_modes(&out.path, &mesh, &res).context("writing the mode shapes as VTK")?;
    let w = &case.wing;
    let beam: Vec<f64> = (1..=n_modes.min(3))
        .map(|k| cantilever_frequency_hz(w.length, w.bending_stiffness(w.youngs_modulus), w.mass_per_length(), k))
        .collect();
    let summary = json!({
        "case": case.name,
        "model": "modal",
        "flap_frequency_hz": case.kinematics.frequency,
        "amplitude_rad": case.kinematics.amplitude,
        "natural_frequencies_hz": res.frequencies_hz,
        "mode_classes": res.classes,
        "beam_bending_frequencies_hz": beam,
        "mesh": mesh_summary(case, &mesh),
        "lanczos_steps": res.lanczos_steps,
        "wall_time_s": wall,
    });
    out.write_json("summary.json", &summary)?;
    let mut csv = String::from("mode,frequency_hz,class\n");
    for (i, (f, c)) in res.frequencies_hz.iter().zip(&res.classes).enumerate() {
        csv.push_str(&format!("{},{f:.9e},{}\n", i + 1, serde_json::to_value(c)?.as_str().unwrap_or("?")));
    }
    out.write("modes.csv", csv.as_bytes())?;
    Ok(res)
}

/// Nonlinear static deflection under the case's `[load]`; writes summary.json, steps.csv and VTK.
pub fn run_static(case: &Case, out: &OutputDir) -> Result<statics::StaticResult> {
    let start = Instant::now();
    let mesh = build_mesh(case)?;
    let mat = material(case)?;
    let load = statics::StaticLoad::wing_pressure(&mesh, case.load.pressure, case.load.follower)
        .with_context(|| format!("case {}: the mesh lacks the sets the wing load needs", case.name))?;
    let opts = statics::StaticOptions::default();
    let res = statics::solve(&mesh, &mat, &load, case.load.steps, &opts).with_context(|| format!("case {}: nonlinear statics", case.name))?;
    let wall = start.elapsed().as_secs_f64();
    let cell = statics::element_stresses(&mesh, &mat, opts.formulation, &res.u, &res.alpha)?;
    let nodal = statics::nodal_stresses(&mesh, &mat, opts.formulation, &res.u, &res.alpha)?;
    vtk::write_state(&out.file("deformed.vtu"), &mesh, &res.u, &cell, Some(&nodal)).context("writing the deformed state as VTK")?;
    vtk::write_pvd(&out.file("static.pvd"), &[(1.0, "deformed.vtu".to_string())]).context("writing static.pvd")?;
    let w = &case.wing;
    let linear = case.load.pressure * w.chord * w.length.powi(4) / (8.0 * w.bending_stiffness(w.youngs_modulus));
    let summary = json!({
        "case": case.name,
        "model": "static",
        "tip": {
            "static_deflection_m": res.tip_deflection,
            "static_pull_in_m": res.tip_pull_in,
            "linear_beam_estimate_m": -linear,
        },
        "load": { "pressure_pa": case.load.pressure, "follower": case.load.follower, "steps": case.load.steps },
        "newton": {
            "iterations": res.history.iter().map(|h| h.iterations).sum::<usize>(),
            "cutbacks": res.cutbacks,
            "factorizations": res.factorizations,
        },
        "mesh": mesh_summary(case, &mesh),
        "wall_time_s": wall,
    });
    out.write_json("summary.json", &summary)?;
    let mut csv = String::from("load_factor,iterations,tip_deflection,tip_pull_in\n");
    for h in &res.history {
        csv.push_str(&format!("{:.9e},{},{:.9e},{:.9e}\n", h.load_factor, h.iterations, h.tip_deflection, h.tip_pull_in));
    }
    out.write("steps.csv", csv.as_bytes())?;
    Ok(res)
}
