//! Benchmarks of the structural FE core (harness = false; `cargo bench --bench fem`).
//!
//! For the paper's mesh [40, 16, 4] (2560 bricks, ~10k DOFs) and the one-layer mesh [40, 16, 1]:
//! element tangent (per element, serial kernel, and the parallel assembly of the whole mesh), numeric
//! Cholesky factorization (symbolic analysis reused) with faer's AMD and with the nested-dissection
//! ordering offered, the symmetric indefinite L B Lᵀ, and the full modal solve of the first 6 modes.
//! Each figure is the median of several repetitions; the target is the paper mesh's 6 modes in < 1 s.

use flapfsi::fem::assembly::Assembler;
use flapfsi::fem::hex8::{self, ElementOutput, Enhanced, Formulation};
use flapfsi::fem::linsolve::SparseSolver;
use flapfsi::fem::material::StVenantKirchhoff;
use flapfsi::fem::mesh::Mesh;
use flapfsi::fem::modal;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Best of `reps` timings (after a warm-up): the least noisy figure on a shared machine.
fn best<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    let _ = f();
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    let _ = f(); // warm-up
    median(
        (0..reps)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(f());
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// On a worker of the global pool, as the command line runs (`flapfsi::numeric::on_worker`).
fn main() {
    flapfsi::numeric::on_worker(bench)
}

fn bench() {
    let mat = StVenantKirchhoff::new(9.085e9, 0.3, 1200.0).unwrap();
    println!("threads: {}", rayon::current_num_threads());
    for div in [[40, 16, 4], [40, 16, 1]] {
        let mesh = Mesh::wing(0.05, 0.02, 1.7e-4, div).unwrap();
        let root = mesh.node_set("root").unwrap().to_vec();
        let mask = mesh.clamp_mask(&root);
        // a deformed state (so that the local enhanced iteration works): first bending shape, 1 mm tip
        let u: Vec<f64> = (0..mesh.n_dofs())
            .map(|d| if d % 3 == 2 { let y = mesh.nodes[d / 3][1] / 0.05; 1e-3 * y * y } else { 0.0 })
            .collect();
        let x0 = mesh.element_coords(100);
        let c = mesh.elements[100];
        let ue: [[f64; 3]; 8] = std::array::from_fn(|a| [u[3 * c[a]], u[3 * c[a] + 1], u[3 * c[a] + 2]]);
        let mut out = ElementOutput::default();
        let n_el = 2000;
        let t_el = time(5, || {
            for _ in 0..n_el {
                let mut alpha = Enhanced::zeros();
                hex8::internal_force_tangent(&x0, &ue, &mut alpha, &mat, Formulation::Enhanced, &mut out).unwrap();
            }
        }) / n_el as f64;
        let t_full = time(5, || {
            for _ in 0..n_el {
                let mut alpha = Enhanced::zeros();
                hex8::internal_force_tangent(&x0, &ue, &mut alpha, &mat, Formulation::Full, &mut out).unwrap();
            }
        }) / n_el as f64;
        let mut asm = Assembler::new(&mesh, &mask, Formulation::Enhanced).unwrap();
        let t_asm = time(5, || {
            asm.evaluate(&mesh, &mat, &u).unwrap();
            asm.tangent_values()
        });
        let t_eval = time(5, || asm.evaluate(&mesh, &mat, &u).unwrap());
        let t_scatter = time(5, || asm.tangent_values());
        // the dynamics' evaluations: one-step update of the enhanced parameters, with and without tangents
        // (a force-only pass keeps the enhanced-strain blocks of the last pass with tangents)
        let mut dyn_asm = Assembler::new(&mesh, &mask, Formulation::Enhanced).unwrap();
        dyn_asm.set_enhanced_update(true);
        let t_dyn = time(10, || dyn_asm.evaluate(&mesh, &mat, &u).unwrap());
        let t_dyn_force = time(10, || dyn_asm.evaluate_force(&mesh, &mat, &u).unwrap());
        println!(
            "mesh {div:?}: dynamics evaluation with tangents {:.2} us per element, force only {:.2} us per element",
            1e6 * t_dyn / mesh.elements.len() as f64,
            1e6 * t_dyn_force / mesh.elements.len() as f64
        );
        let b_dyn = best(20, || dyn_asm.evaluate(&mesh, &mat, &u).unwrap());
        let b_force = best(20, || dyn_asm.evaluate_force(&mesh, &mat, &u).unwrap());
        dyn_asm.evaluate(&mesh, &mat, &u).unwrap();
        let mut sv = vec![0.0; dyn_asm.nnz()];
        let b_scatter = best(20, || dyn_asm.tangent_values_into(&mut sv));
        println!(
            "mesh {div:?}: best of 20: dynamics evaluation with tangents {:.2} us per element, force only {:.2} us per element; tangent_values_into {:.2} ms",
            1e6 * b_dyn / mesh.elements.len() as f64,
            1e6 * b_force / mesh.elements.len() as f64,
            1e3 * b_scatter
        );
        if std::env::var("FLAPFSI_BENCH_FEM_OPS").as_deref() == Ok("1") {
            // the per-operation figures of the dynamics only (factorization below)
            let k = { asm.evaluate(&mesh, &mat, &vec![0.0; mesh.n_dofs()]).unwrap(); asm.tangent() };
            let mut nd = SparseSolver::new(asm.pattern());
            nd.set_ordering(flapfsi::fem::ordering::nested_dissection(&mesh, &asm.dofs.eq));
            nd.factor_spd(&k).unwrap();
            let b_fact = best(20, || nd.factor_spd(&k).unwrap());
            println!("mesh {div:?}: best of 20: numeric Cholesky {:.2} ms", 1e3 * b_fact);
            continue;
        }
        asm.evaluate(&mesh, &mat, &vec![0.0; mesh.n_dofs()]).unwrap();
        let t_eval0 = time(5, || asm.evaluate(&mesh, &mat, &vec![0.0; mesh.n_dofs()]).unwrap());
        let k = asm.tangent();
        let mut solver = SparseSolver::new(asm.pattern());
        solver.factor_spd(&k).unwrap(); // symbolic analysis once
        let t_fact = time(5, || solver.factor_spd(&k).unwrap());
        let mut b = vec![1.0; asm.dofs.n_free()];
        let t_solve = time(10, || solver.solve_in_place(&mut b).unwrap());
        // the same with the nested-dissection ordering offered (kept if its factor is smaller), and the
        // symmetric indefinite L B Lᵀ (the fallback for a symmetric S that is not SPD)
        let mut nd = SparseSolver::new(asm.pattern());
        nd.set_ordering(flapfsi::fem::ordering::nested_dissection(&mesh, &asm.dofs.eq));
        nd.factor_spd(&k).unwrap();
        let t_fact_nd = time(5, || nd.factor_spd(&k).unwrap());
        let t_solve_nd = time(10, || nd.solve_in_place(&mut b).unwrap());
        let t_lblt = time(5, || nd.factor_symmetric_indefinite(&k).unwrap());
        println!(
            "mesh {div:?}: Cholesky factor entries AMD {} / with nested dissection offered {}; numeric Cholesky {:.1} ms, solve {:.2} ms; L B Lᵀ {:.1} ms",
            solver.factor_nnz().unwrap(),
            nd.factor_nnz().unwrap(),
            1e3 * t_fact_nd,
            1e3 * t_solve_nd,
            1e3 * t_lblt
        );
        let mut steps = 0;
        let t_modal = time(3, || {
            let r = modal::solve(&mesh, &mat, &root, 6).unwrap();
            steps = r.lanczos_steps;
            r
        });
        println!(
            "mesh {div:?}: parallel evaluate deformed {:.1} ms, undeformed {:.1} ms, serial scatter {:.1} ms",
            1e3 * t_eval,
            1e3 * t_eval0,
            1e3 * t_scatter
        );
        println!(
            "mesh {div:?}: {} DOFs free, {} nnz | EAS element tangent {:.2} us (plain brick {:.2} us) | assembly (evaluate + scatter) {:.1} ms | numeric Cholesky {:.1} ms | solve {:.2} ms | modal 6 modes {:.3} s ({} Lanczos steps)",
            asm.dofs.n_free(),
            asm.nnz(),
            1e6 * t_el,
            1e6 * t_full,
            1e3 * t_asm,
            1e3 * t_fact,
            1e3 * t_solve,
            t_modal,
            steps
        );
    }
}
