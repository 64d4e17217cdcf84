//! The bound vortex lattice: quadrilateral vortex rings on a (possibly deforming) mid-surface.
//!
//! The mid-surface is given as a structured grid of `(ns + 1) × (nc + 1)` points `P(i, j)`, chord index
//! `i = 0..=nc` from the leading edge (x = −c/2 at rest) to the trailing edge, span index `j = 0..=ns`
//! from the root to the tip. Panel `k = j·nc + i` is the quadrilateral `P(i,j) P(i,j+1) P(i+1,j+1) P(i+1,j)`.
//!
//! **Ring placement** (Katz & Plotkin §12.3, §13.12): each ring is shifted a fraction `f` of its panel
//! downstream along the chord, `R(i, j) = P(i, j) + f (P(i+1, j) − P(i, j))` (the last row extrapolated
//! a fraction `f` beyond the trailing edge), and the collocation point sits at chordwise fraction
//! `0.5 + f` of the panel, mid-span of it. `f = 1/4` is the standard lifting-surface placement: the
//! leading segment at the panel's quarter chord and the collocation point at its three-quarter chord
//! (the 2-D lumped-vortex rule that satisfies the Kutta condition exactly for a flat plate); it is the
//! default for the UVLM. `f = 0` puts the rings on the panel edges with collocation at the centroid (a
//! constant-doublet panel method); it is used for the potential-flow added mass, where no Kutta condition
//! applies at either edge.
//!
//! Ring vertices are ordered `R(i,j) → R(i,j+1) → R(i+1,j+1) → R(i+1,j)`; with the normal
//! `n = (R3 − R1) × (R2 − R4)` (+z for the wing at rest) a positive circulation Γ makes a bound vortex along
//! +y at the leading segment and gives lift along +n.
//!
//! The geometry is held in the **body frame** (the wing's own frame, rigidly moving with the root). The
//! influence of the bound rings on the collocation points, projected on the normals, does not change under
//! rigid motion, so the solver refactorises its matrix only when the body-frame shape changes.

use nalgebra::Vector3;

/// Errors building a lattice.
#[derive(Debug, thiserror::Error)]
pub enum LatticeError {
    #[error("lattice needs at least 1 x 1 panels, got {ns} (span) x {nc} (chord)")]
    TooFewPanels { ns: usize, nc: usize },
    #[error("lattice grid has {got} points, expected (ns + 1)(nc + 1) = {expected}")]
    GridSize { got: usize, expected: usize },
    #[error("lattice point {index} is not finite: {point:?}")]
    NotFinite { index: usize, point: [f64; 3] },
    #[error("lattice panel {panel} (span {j}, chord {i}) is degenerate (area {area:e} m^2)")]
    Degenerate { panel: usize, i: usize, j: usize, area: f64 },
    #[error("ring placement fraction {0} must lie in [0, 0.5]")]
    Placement(f64),
}

/// The four free edges of the structured lattice, for wake shedding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Edge {
    /// i = 0.
    Leading,
    /// i = nc.
    Trailing,
    /// j = ns.
    Tip,
    /// j = 0.
    Root,
}

/// Quadrilateral vortex rings on a structured mid-surface grid.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Lattice {
    /// Span panels.
    pub ns: usize,
    /// Chord panels.
    pub nc: usize,
    /// Chordwise ring offset as a fraction of the panel (1/4: quarter-chord rings; 0: rings on panel edges).
    pub placement: f64,
    /// Spanwise inset of the ring lattice at the root and tip edges, as a fraction of the end panel's width
    /// (Hough 1973: a quarter-panel inset at free side edges removes the first-order tip error of a uniform
    /// lattice; 0 = rings end on the edge).
    pub span_inset: [f64; 2],
    /// Chordwise inset of the ring lattice at the leading and trailing edges, as a fraction of the end
    /// panel's chord (used with `placement = 0` for the added-mass solve, where both edges are free).
    pub chord_inset: [f64; 2],
    /// Mid-surface grid points, body frame, index `j (nc+1) + i`.
    pub grid: Vec<Vector3<f64>>,
    /// Ring vertices, same indexing as `grid`.
    pub rings: Vec<Vector3<f64>>,
    /// Collocation points, per panel `j nc + i`.
    pub colloc: Vec<Vector3<f64>>,
    /// Unit normals at the collocation points.
    pub normals: Vec<Vector3<f64>>,
    /// Mid-surface panel areas.
    pub areas: Vec<f64>,
}

impl Lattice {
    /// Number of panels (= rings = unknowns).
    pub fn n(&self) -> usize {
        self.ns * self.nc
    }
    /// Grid index of point (i chord, j span).
    #[inline]
    pub fn gi(&self, i: usize, j: usize) -> usize {
        j * (self.nc + 1) + i
    }
    /// Panel index of panel (i chord, j span).
    #[inline]
    pub fn pi(&self, i: usize, j: usize) -> usize {
        j * self.nc + i
    }

    /// The rectangular planform of the contract at rest: span `0..length` along +y, chord `−c/2..c/2`
    /// along x, z = 0, with `ns × nc` uniform panels.
    pub fn rectangular(length: f64, chord: f64, ns: usize, nc: usize, placement: f64) -> Result<Lattice, LatticeError> {
        let mut grid = Vec::with_capacity((ns + 1) * (nc + 1));
        for j in 0..=ns {
            for i in 0..=nc {
                grid.push(Vector3::new(-0.5 * chord + chord * i as f64 / nc.max(1) as f64, length * j as f64 / ns.max(1) as f64, 0.0));
            }
        }
        Lattice::from_grid(grid, ns, nc, placement)
    }

    /// A lattice on arbitrary mid-surface grid points (body frame), e.g. a structure's deformed
    /// mid-surface, indexed `j (nc+1) + i` as in the module docs.
    pub fn from_grid(grid: Vec<Vector3<f64>>, ns: usize, nc: usize, placement: f64) -> Result<Lattice, LatticeError> {
        if ns == 0 || nc == 0 {
            return Err(LatticeError::TooFewPanels { ns, nc });
        }
        if !(0.0..=0.5).contains(&placement) {
            return Err(LatticeError::Placement(placement));
        }
        let mut l = Lattice {
            ns,
            nc,
            placement,
            span_inset: [0.0, 0.0],
            chord_inset: [0.0, 0.0],
            grid: Vec::new(),
            rings: vec![Vector3::zeros(); (ns + 1) * (nc + 1)],
            colloc: vec![Vector3::zeros(); ns * nc],
            normals: vec![Vector3::zeros(); ns * nc],
            areas: vec![0.0; ns * nc],
        };
        l.set_shape(grid)?;
        Ok(l)
    }

    /// Replaces the body-frame shape (same grid size) and recomputes rings, collocation points,
    /// normals and areas.
    pub fn set_shape(&mut self, grid: Vec<Vector3<f64>>) -> Result<(), LatticeError> {
        let (ns, nc) = (self.ns, self.nc);
        let expected = (ns + 1) * (nc + 1);
        if grid.len() != expected {
            return Err(LatticeError::GridSize { got: grid.len(), expected });
        }
        if let Some((index, p)) = grid.iter().enumerate().find(|(_, p)| !p.iter().all(|v| v.is_finite())) {
            return Err(LatticeError::NotFinite { index, point: [p.x, p.y, p.z] });
        }
        self.grid = grid;
        self.rings = self.ring_field(&self.grid);
        for j in 0..ns {
            for i in 0..nc {
                let k = self.pi(i, j);
                let [a, b, c, d] = self.panel_corners(i, j);
                let n = (c - a).cross(&(b - d));
                let area = 0.5 * n.norm();
                if !(area > 0.0) {
                    return Err(LatticeError::Degenerate { panel: k, i, j, area });
                }
                self.areas[k] = area;
                self.normals[k] = n / (2.0 * area);
                self.colloc[k] = self.bilinear_point(i, j, &self.grid);
            }
        }
        Ok(())
    }

    /// The shortest edge of any panel of the grid, m (the length the vortex core is measured against,
    /// [`super::uvlm::MAX_CORE_PER_PANEL_EDGE`]).
    pub fn shortest_panel_edge(&self) -> f64 {
        let mut h = f64::INFINITY;
        for j in 0..self.ns {
            for i in 0..self.nc {
                let p = self.panel_corners(i, j);
                for e in 0..4 {
                    h = h.min((p[(e + 1) % 4] - p[e]).norm());
                }
            }
        }
        h
    }

    /// The panel's grid corners `P(i,j), P(i,j+1), P(i+1,j+1), P(i+1,j)`.
    pub fn panel_corners(&self, i: usize, j: usize) -> [Vector3<f64>; 4] {
        [self.grid[self.gi(i, j)], self.grid[self.gi(i, j + 1)], self.grid[self.gi(i + 1, j + 1)], self.grid[self.gi(i + 1, j)]]
    }

    /// The ring of panel (i, j), body frame.
    pub fn ring(&self, i: usize, j: usize) -> [Vector3<f64>; 4] {
        [self.rings[self.gi(i, j)], self.rings[self.gi(i, j + 1)], self.rings[self.gi(i + 1, j + 1)], self.rings[self.gi(i + 1, j)]]
    }

    /// Interpolates a per-grid-point field (positions or velocities) to the collocation point of
    /// panel (i, j) with the collocation point's bilinear weights.
    pub fn bilinear_point(&self, i: usize, j: usize, field: &[Vector3<f64>]) -> Vector3<f64> {
        // chordwise: the centre of the ring, which spans [f + lo, 1 + f - hi] of the panel
        let f = self.placement;
        let clo = if i == 0 { self.chord_inset[0] } else { 0.0 };
        let chi = if i + 1 == self.nc { self.chord_inset[1] } else { 0.0 };
        let xi = f + 0.5 * (1.0 + clo - chi);
        // mid-span of the ring, which is inset at the end rows
        let lo = if j == 0 { self.span_inset[0] } else { 0.0 };
        let hi = if j + 1 == self.ns { 1.0 - self.span_inset[1] } else { 1.0 };
        let eta = 0.5 * (lo + hi);
        let p00 = field[self.gi(i, j)];
        let p10 = field[self.gi(i + 1, j)];
        let p01 = field[self.gi(i, j + 1)];
        let p11 = field[self.gi(i + 1, j + 1)];
        (1.0 - xi) * (1.0 - eta) * p00 + xi * (1.0 - eta) * p10 + (1.0 - xi) * eta * p01 + xi * eta * p11
    }

    /// Interpolates a per-grid-point field to the ring vertices (the same rule that places the rings).
    pub fn ring_field(&self, field: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let f = self.placement;
        let mut out = vec![Vector3::zeros(); field.len()];
        for j in 0..=self.ns {
            for i in 0..=self.nc {
                let p = field[self.gi(i, j)];
                out[self.gi(i, j)] = if i < self.nc {
                    p + f * (field[self.gi(i + 1, j)] - p)
                } else {
                    p + f * (p - field[self.gi(i - 1, j)])
                };
            }
        }
        let [r, t] = self.span_inset;
        let nc = self.nc;
        let ns = self.ns;
        let [le, te] = self.chord_inset;
        for j in 0..=ns {
            let (a0, a1) = (out[self.gi(0, j)], out[self.gi(1, j)]);
            let (b0, b1) = (out[self.gi(nc, j)], out[self.gi(nc - 1, j)]);
            out[self.gi(0, j)] = a0 + le * (a1 - a0);
            out[self.gi(nc, j)] = b0 + te * (b1 - b0);
        }
        for i in 0..=nc {
            let (a0, a1) = (out[self.gi(i, 0)], out[self.gi(i, 1)]);
            let (b0, b1) = (out[self.gi(i, ns)], out[self.gi(i, ns - 1)]);
            out[self.gi(i, 0)] = a0 + r * (a1 - a0);
            out[self.gi(i, ns)] = b0 + t * (b1 - b0);
        }
        out
    }

    /// Sets the chordwise inset of the rings at the leading and trailing edges.
    pub fn with_chord_inset(mut self, le: f64, te: f64) -> Result<Lattice, LatticeError> {
        if !(0.0..=0.5).contains(&le) || !(0.0..=0.5).contains(&te) {
            return Err(LatticeError::Placement(le.max(te)));
        }
        self.chord_inset = [le, te];
        let g = std::mem::take(&mut self.grid);
        self.set_shape(g)?;
        Ok(self)
    }

    /// Sets the spanwise inset of the rings at the root and tip edges (see [`Lattice::span_inset`]).
    pub fn with_span_inset(mut self, root: f64, tip: f64) -> Result<Lattice, LatticeError> {
        if !(0.0..=0.5).contains(&root) || !(0.0..=0.5).contains(&tip) {
            return Err(LatticeError::Placement(root.max(tip)));
        }
        self.span_inset = [root, tip];
        let g = std::mem::take(&mut self.grid);
        self.set_shape(g)?;
        Ok(self)
    }

    /// Interpolates a per-grid-point field to the collocation points.
    pub fn colloc_field(&self, field: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let mut out = Vec::with_capacity(self.n());
        for j in 0..self.ns {
            for i in 0..self.nc {
                out.push(self.bilinear_point(i, j, field));
            }
        }
        out
    }

    /// Ring-vertex grid indices along one edge, in the direction in which that edge's bound segments run
    /// (the wake sheet shed from it is built on this chain), with the panel adjacent to each segment and
    /// whether the ring's own segment runs along (+1) or against (−1) the chain.
    pub fn edge_chain(&self, edge: Edge) -> (Vec<usize>, Vec<(usize, f64)>) {
        let (ns, nc) = (self.ns, self.nc);
        match edge {
            // ring segment R(i,j) -> R(i,j+1) at i = 0 runs along +j
            Edge::Leading => ((0..=ns).map(|j| self.gi(0, j)).collect(), (0..ns).map(|j| (self.pi(0, j), 1.0)).collect()),
            // segment R(nc,j+1) -> R(nc,j) runs along -j: chain along +j, sign -1
            Edge::Trailing => ((0..=ns).map(|j| self.gi(nc, j)).collect(), (0..ns).map(|j| (self.pi(nc - 1, j), -1.0)).collect()),
            // segment R(i,ns) -> R(i+1,ns) runs along +i
            Edge::Tip => ((0..=nc).map(|i| self.gi(i, ns)).collect(), (0..nc).map(|i| (self.pi(i, ns - 1), 1.0)).collect()),
            // segment R(i+1,0) -> R(i,0) runs along -i
            Edge::Root => ((0..=nc).map(|i| self.gi(i, 0)).collect(), (0..nc).map(|i| (self.pi(i, 0), -1.0)).collect()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangular_geometry() {
        let l = Lattice::rectangular(0.05, 0.02, 4, 2, 0.25).unwrap();
        assert_eq!(l.n(), 8);
        let s: f64 = l.areas.iter().sum();
        assert!((s - 1e-3).abs() < 1e-15);
        for n in &l.normals {
            assert!((n - Vector3::z()).norm() < 1e-12);
        }
        // collocation at the panel's 3/4 chord
        assert!((l.colloc[0].x - (-0.01 + 0.75 * 0.01)).abs() < 1e-15);
        // last ring row a quarter panel behind the trailing edge
        assert!((l.rings[l.gi(2, 0)].x - (0.01 + 0.25 * 0.01)).abs() < 1e-15);
    }

    #[test]
    fn bad_grids_are_errors() {
        assert!(matches!(Lattice::rectangular(1.0, 1.0, 0, 2, 0.25), Err(LatticeError::TooFewPanels { .. })));
        assert!(matches!(Lattice::from_grid(vec![Vector3::zeros(); 3], 1, 1, 0.25), Err(LatticeError::GridSize { .. })));
        assert!(matches!(Lattice::from_grid(vec![Vector3::zeros(); 4], 1, 1, 0.25), Err(LatticeError::Degenerate { .. })));
    }
}
