//! VTK output for ParaView: `.vtu` unstructured grids (via `vtkio`, XML format) of the reference mesh
//! with point vectors (mode shapes, displacements) and cell data (stress), and the small `.pvd`
//! collection XML written by hand. Every file is written atomically: to a temporary file in the same
//! directory, then renamed, so a reader never sees a partial file.

use super::mesh::Mesh;
use super::modal::ModalResult;
use std::io::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;
use vtkio::model::{Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version, VertexNumbers, Vtk};

/// VTK output failures.
#[derive(Debug, Error)]
pub enum VtkError {
    /// File-system error.
    #[error("cannot write {path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// vtkio could not serialise the data.
    #[error("cannot encode VTK file {path}: {message}")]
    Encode {
        /// File.
        path: PathBuf,
        /// vtkio's message.
        message: String,
    },
    /// An array has the wrong length.
    #[error("VTK array '{name}' has {got} values, expected {expected}")]
    Length {
        /// Array name.
        name: String,
        /// Given length.
        got: usize,
        /// Expected length.
        expected: usize,
    },
}

/// Writes `bytes` to `path` atomically (temporary file in the same directory, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// Writes the reference mesh as a `.vtu` with point vector fields (3 values per node) and cell fields
/// (`ncomp` values per element).
pub fn write_vtu(
    path: &Path,
    mesh: &Mesh,
    point_vectors: &[(&str, &[f64])],
    cell_fields: &[(&str, u32, &[f64])],
) -> Result<(), VtkError> {
    write_vtu_with_point_data(path, mesh, point_vectors, &[], cell_fields)
}

/// As [`write_vtu`], with further point fields of `ncomp` values per node.
pub fn write_vtu_with_point_data(
    path: &Path,
    mesh: &Mesh,
    point_vectors: &[(&str, &[f64])],
    point_fields: &[(&str, u32, &[f64])],
    cell_fields: &[(&str, u32, &[f64])],
) -> Result<(), VtkError> {
    let mut attrs = Attributes::new();
    for (name, ncomp, v) in point_fields {
        let expected = mesh.n_nodes() * *ncomp as usize;
        if v.len() != expected {
            return Err(VtkError::Length { name: name.to_string(), got: v.len(), expected });
        }
        attrs.point.push(Attribute::generic(*name, *ncomp).with_data(v.to_vec()));
    }
    for (name, v) in point_vectors {
        if v.len() != mesh.n_dofs() {
            return Err(VtkError::Length { name: name.to_string(), got: v.len(), expected: mesh.n_dofs() });
        }
        attrs.point.push(Attribute::vectors(*name).with_data(v.to_vec()));
    }
    for (name, ncomp, v) in cell_fields {
        let expected = mesh.elements.len() * *ncomp as usize;
        if v.len() != expected {
            return Err(VtkError::Length { name: name.to_string(), got: v.len(), expected });
        }
        attrs.cell.push(Attribute::generic(*name, *ncomp).with_data(v.to_vec()));
    }
    let points: Vec<f64> = mesh.nodes.iter().flat_map(|p| p.iter().copied()).collect();
    let connectivity: Vec<u64> = mesh.elements.iter().flat_map(|c| c.iter().map(|&n| n as u64)).collect();
    let offsets: Vec<u64> = (1..=mesh.elements.len() as u64).map(|k| 8 * k).collect();
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        title: String::from("flapfsi"),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: points.into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML { connectivity, offsets },
                types: vec![CellType::Hexahedron; mesh.elements.len()],
            },
            data: attrs,
        }),
    };
    let mut buf = Vec::new();
    vtk.write_xml(&mut buf).map_err(|e| VtkError::Encode { path: path.into(), message: e.to_string() })?;
    write_atomic(path, &buf).map_err(|source| VtkError::Io { path: path.into(), source })
}

/// Writes a `.pvd` collection of `(time, file name relative to the .pvd)` entries.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> Result<(), VtkError> {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (t, f) in entries {
        let f = f.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;");
        s.push_str(&format!("    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>\n"));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes()).map_err(|source| VtkError::Io { path: path.into(), source })
}

/// Writes a `.pvd` collection of `(time, part, file)` entries: several data sets per time step (e.g. the
/// structure, the lattice and the wake of a coupled run) shown together as one ParaView scene.
pub fn write_pvd_parts(path: &Path, entries: &[(f64, usize, String)]) -> Result<(), VtkError> {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (t, part, f) in entries {
        let f = f.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;");
        s.push_str(&format!("    <DataSet timestep=\"{t:e}\" group=\"\" part=\"{part}\" file=\"{f}\"/>\n"));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes()).map_err(|source| VtkError::Io { path: path.into(), source })
}

/// Writes each mode as `mode_NN.vtu` (point vectors `mode`, normalised to unit maximum displacement) in
/// `dir`, and `modes.pvd` with the mode number as the time step. Returns the files written.
pub fn write_modes(dir: &Path, mesh: &Mesh, modal: &ModalResult) -> Result<Vec<PathBuf>, VtkError> {
    let mut files = Vec::new();
    let mut entries = Vec::new();
    for (k, m) in modal.modes.iter().enumerate() {
        let max = m.iter().fold(0.0f64, |a, &b| a.max(b.abs())).max(f64::MIN_POSITIVE);
        let v: Vec<f64> = m.iter().map(|x| x / max).collect();
        let name = format!("mode_{:02}.vtu", k + 1);
        let path = dir.join(&name);
        write_vtu(&path, mesh, &[("mode", &v)], &[])?;
        files.push(path);
        entries.push(((k + 1) as f64, name));
    }
    let pvd = dir.join("modes.pvd");
    write_pvd(&pvd, &entries)?;
    files.push(pvd);
    Ok(files)
}

/// Writes a deformed state in `path` (`.vtu`): `displacement` point vectors, `cauchy_stress` cell data
/// (element centroids) and, if given, `nodal_cauchy_stress` point data (6 components each, xx yy zz xy
/// yz zx), plus the von Mises stress of each.
pub fn write_state(
    path: &Path,
    mesh: &Mesh,
    u: &[f64],
    cell_stress: &[[f64; 6]],
    nodal_stress: Option<&[[f64; 6]]>,
) -> Result<(), VtkError> {
    let mises = |s: &[f64; 6]| {
        (0.5 * ((s[0] - s[1]).powi(2) + (s[1] - s[2]).powi(2) + (s[2] - s[0]).powi(2))
            + 3.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]))
            .sqrt()
    };
    let cs: Vec<f64> = cell_stress.iter().flat_map(|v| v.iter().copied()).collect();
    let cm: Vec<f64> = cell_stress.iter().map(mises).collect();
    let cells: Vec<(&str, u32, &[f64])> = vec![("cauchy_stress", 6, &cs), ("von_mises", 1, &cm)];
    match nodal_stress {
        None => write_vtu(path, mesh, &[("displacement", u)], &cells),
        Some(ns) => {
            if ns.len() != mesh.n_nodes() {
                return Err(VtkError::Length { name: "nodal_cauchy_stress".into(), got: 6 * ns.len(), expected: 6 * mesh.n_nodes() });
            }
            let ps: Vec<f64> = ns.iter().flat_map(|v| v.iter().copied()).collect();
            let pm: Vec<f64> = ns.iter().map(mises).collect();
            write_vtu_with_point_data(path, mesh, &[("displacement", u)], &[("nodal_cauchy_stress", 6, &ps), ("nodal_von_mises", 1, &pm)], &cells)
        }
    }
}
