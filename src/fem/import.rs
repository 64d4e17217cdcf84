//! Import of hexahedral meshes: Gmsh `.msh` 4.1 ASCII and Abaqus/CalculiX `.inp`.
//!
//! Both formats are read into a [`Mesh`] with 0-based node indices; element ids of the file are kept in
//! [`ImportedMesh::element_ids`] so that errors can name them. A mesh must contain a node set (Abaqus
//! `*NSET, NSET=ROOT`) or physical group (Gmsh, any dimension) named `root` (case-insensitive): the
//! clamped / driven root of the wing. Other named sets are kept (lower-case names) and the wing sets of
//! [`Mesh::derive_wing_sets`] are added. Element node order is the same in both formats and in
//! [`super::hex8::NODE_XI`]. Abaqus C3D8, C3D8I and C3D8R are all read as 8-node bricks (the solver's
//! formulation is chosen separately); any other element type is an error naming its line.

use super::hex8;
use super::mesh::Mesh;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Mesh-import failures, naming the file and the line or element at fault.
#[derive(Debug, Error)]
pub enum ImportError {
    /// The file could not be read.
    #[error("cannot read mesh file {path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The extension is neither `.msh` nor `.inp`.
    #[error("mesh file {path}: unknown format (expected a .msh (Gmsh 4.1 ASCII) or .inp (Abaqus/CalculiX) file)")]
    UnknownFormat {
        /// File.
        path: PathBuf,
    },
    /// A line does not parse.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// File.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was expected.
        message: String,
    },
    /// An element refers to a node id that is not defined.
    #[error("{path}:{line}: element {element} refers to undefined node {node}")]
    UnknownNode {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Element id in the file.
        element: i64,
        /// Node id in the file.
        node: i64,
    },
    /// An element is inverted or degenerate.
    #[error("{path}:{line}: element {element} is inverted or degenerate (minimum Jacobian determinant {min_jacobian:.3e})")]
    Inverted {
        /// File.
        path: PathBuf,
        /// 1-based line of the element's definition.
        line: usize,
        /// Element id in the file.
        element: i64,
        /// Smallest Jacobian determinant.
        min_jacobian: f64,
    },
    /// No hexahedral elements were found.
    #[error("{path}: no 8-node hexahedral elements found")]
    NoElements {
        /// File.
        path: PathBuf,
    },
    /// The mesh has no root set.
    #[error("{path}: no node set / physical group named 'root' (the clamped wing root); add one, e.g. '*NSET, NSET=ROOT' or a Gmsh physical surface \"root\"")]
    MissingRoot {
        /// File.
        path: PathBuf,
    },
}

/// A mesh read from a file, with the file's element ids and definition lines.
#[derive(Debug, Clone)]
pub struct ImportedMesh {
    /// The mesh (0-based indices, named sets).
    pub mesh: Mesh,
    /// File id of each element.
    pub element_ids: Vec<i64>,
    /// 1-based line of each element's definition.
    pub element_lines: Vec<usize>,
}

/// Reads a `.msh` (Gmsh 4.1 ASCII) or `.inp` (Abaqus/CalculiX) hexahedral mesh, validates it (every
/// element positive Jacobian, a `root` set) and derives the wing sets.
pub fn read_mesh(path: impl AsRef<Path>) -> Result<Mesh, ImportError> {
    Ok(read_mesh_detailed(path)?.mesh)
}

/// As [`read_mesh`], also returning the file's element ids and lines.
pub fn read_mesh_detailed(path: impl AsRef<Path>) -> Result<ImportedMesh, ImportError> {
    let path = path.as_ref();
    let text = crate::post::output::read_input(path).map_err(|source| ImportError::Io { path: path.into(), source })?;
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("inp") => parse_inp(&text, path),
        Some("msh") => parse_msh(&text, path),
        _ => Err(ImportError::UnknownFormat { path: path.into() }),
    }
}

/// What either reader collects before the mesh is checked and built.
#[derive(Default)]
struct Raw {
    nodes: Vec<[f64; 3]>,
    node_index: HashMap<i64, usize>,
    elements: Vec<[i64; 8]>,
    element_ids: Vec<i64>,
    element_lines: Vec<usize>,
    node_sets: BTreeMap<String, Vec<i64>>,
}

fn finish(raw: Raw, path: &Path) -> Result<ImportedMesh, ImportError> {
    if raw.elements.is_empty() {
        return Err(ImportError::NoElements { path: path.into() });
    }
    let mut elements = Vec::with_capacity(raw.elements.len());
    for (k, e) in raw.elements.iter().enumerate() {
        let mut c = [0usize; 8];
        for a in 0..8 {
            c[a] = *raw.node_index.get(&e[a]).ok_or(ImportError::UnknownNode {
                path: path.into(),
                line: raw.element_lines[k],
                element: raw.element_ids[k],
                node: e[a],
            })?;
        }
        let x: [[f64; 3]; 8] = std::array::from_fn(|a| raw.nodes[c[a]]);
        let repeated = (0..8).any(|a| (a + 1..8).any(|b| c[a] == c[b]));
        let mj = if repeated { 0.0 } else { hex8::min_jacobian(&x) };
        let vol = hex8::volume(&x).unwrap_or(0.0).abs().max(f64::MIN_POSITIVE);
        if !(mj > 1e-10 * vol / 8.0) || !mj.is_finite() {
            return Err(ImportError::Inverted { path: path.into(), line: raw.element_lines[k], element: raw.element_ids[k], min_jacobian: mj });
        }
        elements.push(c);
    }
    let mut mesh = Mesh { nodes: raw.nodes, elements, ..Default::default() };
    for (name, ids) in raw.node_sets {
        let mut v: Vec<usize> = ids.iter().filter_map(|i| raw.node_index.get(i).copied()).collect();
        v.sort_unstable();
        v.dedup();
        mesh.node_sets.insert(name, v);
    }
    if mesh.node_sets.get("root").is_none_or(|s| s.is_empty()) {
        return Err(ImportError::MissingRoot { path: path.into() });
    }
    mesh.derive_wing_sets();
    Ok(ImportedMesh { mesh, element_ids: raw.element_ids, element_lines: raw.element_lines })
}

fn perr(path: &Path, line: usize, message: impl Into<String>) -> ImportError {
    ImportError::Parse { path: path.into(), line, message: message.into() }
}

/// Parameters of an Abaqus keyword line, upper-cased keys.
fn keyword_params(line: &str) -> (String, HashMap<String, String>) {
    let mut parts = line[1..].split(',');
    let kw = parts.next().unwrap_or("").trim().to_ascii_uppercase();
    let mut params = HashMap::new();
    for p in parts {
        let mut kv = p.splitn(2, '=');
        let k = kv.next().unwrap_or("").trim().to_ascii_uppercase();
        let v = kv.next().unwrap_or("").trim().to_string();
        if !k.is_empty() {
            params.insert(k, v);
        }
    }
    (kw, params)
}

fn parse_inp(text: &str, path: &Path) -> Result<ImportedMesh, ImportError> {
    #[derive(PartialEq)]
    enum Mode {
        Skip,
        Node(Option<String>),
        Element(Option<String>),
        Nset(String, bool),
        Elset(String, bool),
    }
    let mut raw = Raw::default();
    let mut elsets: BTreeMap<String, Vec<i64>> = BTreeMap::new();
    let mut mode = Mode::Skip;
    let mut pending: Vec<i64> = Vec::new();
    let mut pending_line = 0;
    let lines: Vec<&str> = text.lines().collect();
    for (k, raw_line) in lines.iter().enumerate() {
        let ln = k + 1;
        let line = raw_line.trim();
        if line.is_empty() || line.starts_with("**") {
            continue;
        }
        if line.starts_with('*') {
            if !pending.is_empty() {
                return Err(perr(path, pending_line, "element definition continues past the end of its block"));
            }
            let (kw, params) = keyword_params(line);
            mode = match kw.as_str() {
                "NODE" => Mode::Node(params.get("NSET").map(|s| s.to_ascii_lowercase())),
                "ELEMENT" => {
                    let ty = params.get("TYPE").map(|s| s.to_ascii_uppercase()).unwrap_or_default();
                    if !matches!(ty.as_str(), "C3D8" | "C3D8I" | "C3D8R" | "C3D8H" | "C3D8IH") {
                        return Err(perr(path, ln, format!("unsupported element type '{ty}' (only 8-node bricks C3D8, C3D8I, C3D8R are read)")));
                    }
                    Mode::Element(params.get("ELSET").map(|s| s.to_ascii_lowercase()))
                }
                "NSET" => {
                    let name = params.get("NSET").ok_or_else(|| perr(path, ln, "*NSET without NSET= name"))?;
                    Mode::Nset(name.to_ascii_lowercase(), params.contains_key("GENERATE"))
                }
                "ELSET" => {
                    let name = params.get("ELSET").ok_or_else(|| perr(path, ln, "*ELSET without ELSET= name"))?;
                    Mode::Elset(name.to_ascii_lowercase(), params.contains_key("GENERATE"))
                }
                "INCLUDE" => {
                    return Err(perr(path, ln, "*INCLUDE is not supported: inline the included file"));
                }
                _ => Mode::Skip,
            };
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(|s| s.trim()).filter(|s| !s.is_empty()).collect();
        let ints = |what: &str| -> Result<Vec<i64>, ImportError> {
            fields.iter().map(|f| f.parse::<i64>().map_err(|_| perr(path, ln, format!("expected an integer {what}, found '{f}'")))).collect()
        };
        match &mode {
            Mode::Skip => {}
            Mode::Node(set) => {
                if fields.len() < 3 {
                    return Err(perr(path, ln, "a *NODE line needs: id, x, y[, z]"));
                }
                let id: i64 = fields[0].parse().map_err(|_| perr(path, ln, format!("expected a node id, found '{}'", fields[0])))?;
                let mut x = [0.0; 3];
                for i in 0..3.min(fields.len() - 1) {
                    x[i] = fields[i + 1].parse::<f64>().map_err(|_| perr(path, ln, format!("expected a coordinate, found '{}'", fields[i + 1])))?;
                    if !x[i].is_finite() {
                        return Err(perr(path, ln, format!("coordinate '{}' is not finite", fields[i + 1])));
                    }
                }
                if raw.node_index.insert(id, raw.nodes.len()).is_some() {
                    return Err(perr(path, ln, format!("node {id} is defined twice")));
                }
                raw.nodes.push(x);
                if let Some(s) = set {
                    raw.node_sets.entry(s.clone()).or_default().push(id);
                }
            }
            Mode::Element(set) => {
                if pending.is_empty() {
                    pending_line = ln;
                }
                pending.extend(ints("in the element definition")?);
                if raw_line.trim_end().ends_with(',') && pending.len() < 9 {
                    continue; // continuation line
                }
                if pending.len() != 9 {
                    return Err(perr(path, pending_line, format!("an 8-node brick needs an id and 8 node ids, found {} numbers", pending.len())));
                }
                let id = pending[0];
                raw.elements.push(std::array::from_fn(|a| pending[a + 1]));
                raw.element_ids.push(id);
                raw.element_lines.push(pending_line);
                if let Some(s) = set {
                    elsets.entry(s.clone()).or_default().push(id);
                }
                pending.clear();
            }
            Mode::Nset(name, generate) | Mode::Elset(name, generate) => {
                let v = ints("set member")?;
                let list: Vec<i64> = if *generate {
                    if v.len() < 2 || v.len() > 3 || (v.len() == 3 && v[2] <= 0) {
                        return Err(perr(path, ln, "GENERATE expects: first, last[, increment > 0]"));
                    }
                    let step = if v.len() == 3 { v[2] } else { 1 };
                    (v[0]..=v[1]).step_by(step as usize).collect()
                } else {
                    v
                };
                if matches!(mode, Mode::Nset(..)) {
                    raw.node_sets.entry(name.clone()).or_default().extend(list);
                } else {
                    elsets.entry(name.clone()).or_default().extend(list);
                }
            }
        }
    }
    if !pending.is_empty() {
        return Err(perr(path, pending_line, "incomplete element definition at the end of the file"));
    }
    let mut out = finish(raw, path)?;
    let pos: HashMap<i64, usize> = out.element_ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    for (name, ids) in elsets {
        let v: Vec<usize> = ids.iter().filter_map(|i| pos.get(i).copied()).collect();
        out.mesh.element_sets.insert(name, v);
    }
    Ok(out)
}

/// Line-oriented reader for Gmsh sections.
struct Lines<'a> {
    it: std::iter::Peekable<std::iter::Enumerate<std::str::Lines<'a>>>,
    path: &'a Path,
    line: usize,
}

impl<'a> Lines<'a> {
    fn next(&mut self) -> Result<&'a str, ImportError> {
        match self.it.next() {
            Some((k, l)) => {
                self.line = k + 1;
                Ok(l.trim())
            }
            None => Err(perr(self.path, self.line + 1, "unexpected end of file")),
        }
    }
    fn nums<T: std::str::FromStr>(&mut self, min: usize) -> Result<Vec<T>, ImportError> {
        let l = self.next()?;
        let v: Result<Vec<T>, _> = l.split_whitespace().map(|s| s.parse::<T>()).collect();
        let v = v.map_err(|_| perr(self.path, self.line, format!("expected numbers, found '{l}'")))?;
        if v.len() < min {
            return Err(perr(self.path, self.line, format!("expected at least {min} numbers, found '{l}'")));
        }
        Ok(v)
    }
}

fn parse_msh(text: &str, path: &Path) -> Result<ImportedMesh, ImportError> {
    let mut rd = Lines { it: text.lines().enumerate().peekable(), path, line: 0 };
    let mut raw = Raw::default();
    let mut phys_names: HashMap<(i64, i64), String> = HashMap::new();
    let mut entity_phys: HashMap<(i64, i64), Vec<i64>> = HashMap::new();
    let mut entity_nodes: Vec<((i64, i64), Vec<i64>)> = Vec::new();
    let mut seen_format = false;
    while rd.it.peek().is_some() {
        let l = rd.next()?;
        match l {
            "" => continue,
            "$MeshFormat" => {
                let v: Vec<String> = rd.next()?.split_whitespace().map(String::from).collect();
                if v.len() < 2 || !v[0].starts_with("4.1") {
                    return Err(perr(path, rd.line, format!("only Gmsh format 4.1 is supported, found '{}'", v.join(" "))));
                }
                if v[1] != "0" {
                    return Err(perr(path, rd.line, "binary .msh files are not supported: save as ASCII (Mesh.Binary = 0)"));
                }
                seen_format = true;
            }
            "$PhysicalNames" => {
                let n: usize = rd.nums::<usize>(1)?[0];
                for _ in 0..n {
                    let l = rd.next()?;
                    let mut it = l.splitn(3, char::is_whitespace);
                    let dim = it.next().and_then(|s| s.parse::<i64>().ok());
                    let tag = it.next().and_then(|s| s.parse::<i64>().ok());
                    let name = it.next().map(|s| s.trim().trim_matches('"').to_ascii_lowercase());
                    match (dim, tag, name) {
                        (Some(d), Some(t), Some(nm)) => {
                            phys_names.insert((d, t), nm);
                        }
                        _ => return Err(perr(path, rd.line, format!("expected: dim tag \"name\", found '{l}'"))),
                    }
                }
            }
            "$Entities" => {
                let c = rd.nums::<usize>(4)?;
                for (dim, &count) in c.iter().take(4).enumerate() {
                    for _ in 0..count {
                        let v = rd.nums::<f64>(1)?;
                        // points: tag x y z nphys phys...; others: tag 6 bbox nphys phys... nbound bound...
                        let off = if dim == 0 { 4 } else { 7 };
                        if v.len() <= off {
                            return Err(perr(path, rd.line, "truncated entity line"));
                        }
                        let np = v[off] as usize;
                        if v.len() < off + 1 + np {
                            return Err(perr(path, rd.line, "truncated physical tags"));
                        }
                        let phys: Vec<i64> = v[off + 1..off + 1 + np].iter().map(|t| (*t as i64).abs()).collect();
                        entity_phys.insert((dim as i64, v[0] as i64), phys);
                    }
                }
            }
            "$Nodes" => {
                let h = rd.nums::<i64>(4)?;
                for _ in 0..h[0] {
                    let b = rd.nums::<i64>(4)?;
                    let (dim, tag, parametric, n) = (b[0], b[1], b[2], b[3] as usize);
                    let mut tags = Vec::with_capacity(n);
                    for _ in 0..n {
                        tags.push(rd.nums::<i64>(1)?[0]);
                    }
                    for &t in &tags {
                        let x = rd.nums::<f64>(3)?;
                        let _ = parametric;
                        if raw.node_index.insert(t, raw.nodes.len()).is_some() {
                            return Err(perr(path, rd.line, format!("node {t} is defined twice")));
                        }
                        raw.nodes.push([x[0], x[1], x[2]]);
                    }
                    entity_nodes.push(((dim, tag), tags));
                }
            }
            "$Elements" => {
                let h = rd.nums::<i64>(4)?;
                for _ in 0..h[0] {
                    let b = rd.nums::<i64>(4)?;
                    let (dim, tag, ty, n) = (b[0], b[1], b[2], b[3] as usize);
                    if dim == 3 && ty != 5 {
                        return Err(perr(path, rd.line, format!("unsupported volume element type {ty} (only 8-node hexahedra, Gmsh type 5; recombine and use transfinite volumes)")));
                    }
                    let names: Vec<String> = entity_phys
                        .get(&(dim, tag))
                        .map(|p| p.iter().filter_map(|t| phys_names.get(&(dim, *t)).cloned()).collect())
                        .unwrap_or_default();
                    for _ in 0..n {
                        let v = rd.nums::<i64>(2)?;
                        if dim == 3 {
                            if v.len() != 9 {
                                return Err(perr(path, rd.line, format!("a hexahedron needs a tag and 8 nodes, found {} numbers", v.len())));
                            }
                            raw.elements.push(std::array::from_fn(|a| v[a + 1]));
                            raw.element_ids.push(v[0]);
                            raw.element_lines.push(rd.line);
                        }
                        for nm in &names {
                            raw.node_sets.entry(nm.clone()).or_default().extend_from_slice(&v[1..]);
                        }
                    }
                }
            }
            s if s.starts_with('$') && !s.starts_with("$End") => {
                // skip unknown sections
                let end = format!("$End{}", &s[1..]);
                loop {
                    if rd.next()? == end {
                        break;
                    }
                }
            }
            _ => {}
        }
    }
    if !seen_format {
        return Err(perr(path, 1, "missing $MeshFormat section (not a Gmsh .msh file?)"));
    }
    // nodes classified on physical entities
    for ((dim, tag), tags) in entity_nodes {
        if let Some(p) = entity_phys.get(&(dim, tag)) {
            for t in p {
                if let Some(nm) = phys_names.get(&(dim, *t)) {
                    raw.node_sets.entry(nm.clone()).or_default().extend_from_slice(&tags);
                }
            }
        }
    }
    finish(raw, path)
}

/// Writes a mesh as an Abaqus/CalculiX `.inp` (C3D8I elements, 1-based ids, all node sets), atomically
/// (temporary file in the same directory, then rename).
pub fn write_inp(mesh: &Mesh, path: impl AsRef<Path>, heading: &str) -> std::io::Result<()> {
    super::vtk::write_atomic(path.as_ref(), inp_text(mesh, heading).as_bytes())
}

/// The mesh as Abaqus/CalculiX `.inp` text: `*HEADING`, `*NODE`, `*ELEMENT, TYPE=C3D8I, ELSET=WING`
/// (1-based ids) and every non-empty node set as `*NSET` (upper-case names).
pub fn inp_text(mesh: &Mesh, heading: &str) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "*HEADING\n{heading}");
    let _ = writeln!(s, "*NODE");
    for (i, p) in mesh.nodes.iter().enumerate() {
        let _ = writeln!(s, "{}, {:.12e}, {:.12e}, {:.12e}", i + 1, p[0], p[1], p[2]);
    }
    let _ = writeln!(s, "*ELEMENT, TYPE=C3D8I, ELSET=WING");
    for (e, c) in mesh.elements.iter().enumerate() {
        let ids: Vec<String> = c.iter().map(|n| (n + 1).to_string()).collect();
        let _ = writeln!(s, "{}, {}", e + 1, ids.join(", "));
    }
    for (name, set) in &mesh.node_sets {
        if set.is_empty() {
            continue;
        }
        let _ = writeln!(s, "*NSET, NSET={}", name.to_ascii_uppercase());
        for chunk in set.chunks(16) {
            let ids: Vec<String> = chunk.iter().map(|n| (n + 1).to_string()).collect();
            let _ = writeln!(s, "{}", ids.join(", "));
        }
    }
    s
}
