//! The raw `.msh` 4.1 sections, ASCII or binary, as read from the bytes.
//!
//! Every count, tag and offset comes from the file and is treated as untrusted: reads
//! are bounds-checked, arithmetic is checked, and no buffer is sized from a count
//! before the data for it has been seen.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use super::GmshError;

/// An entity key: `(dimension, tag)`.
pub(super) type EntityKey = (i32, i32);

/// One `$Elements` block of a type flem keeps (points, lines, quads).
#[derive(Debug, Default)]
pub(super) struct Block {
    /// Entity dimension and tag.
    pub entity: EntityKey,
    /// Gmsh element type (15 point, 1 line, 3 quad).
    pub kind: i32,
    /// Element tags.
    pub tags: Vec<u64>,
    /// Node tags, `nodes_per_element(kind)` per element.
    pub nodes: Vec<u64>,
}

/// The sections flem uses.
#[derive(Debug, Default)]
pub(super) struct Raw {
    /// Binary (`file-type` 1) or ASCII.
    pub binary: bool,
    /// `$PhysicalNames`: `(dim, physical tag)` -> name.
    pub names: BTreeMap<EntityKey, String>,
    /// `$Entities`: physical tags of each entity (absolute values).
    pub entities: HashMap<EntityKey, Vec<i32>>,
    /// Whether an `$Entities` section was read.
    pub has_entities: bool,
    /// `$Nodes`: tag and `[x, y, z]`.
    pub nodes: Vec<(u64, [f64; 3])>,
    /// Whether a `$Nodes` section was read.
    pub has_nodes: bool,
    /// Node tags classified on point entities (dimension 0).
    pub point_nodes: HashMap<i32, Vec<u64>>,
    /// `$Elements` blocks of points, lines and quads.
    pub blocks: Vec<Block>,
    /// Whether an `$Elements` section was read.
    pub has_elements: bool,
}

/// Number of nodes of the Gmsh element types, with a description.
pub(super) fn element_type(kind: i32) -> Option<(usize, &'static str)> {
    Some(match kind {
        1 => (2, "2-node line"),
        2 => (3, "3-node triangle"),
        3 => (4, "4-node quadrilateral"),
        4 => (4, "4-node tetrahedron"),
        5 => (8, "8-node hexahedron"),
        6 => (6, "6-node prism"),
        7 => (5, "5-node pyramid"),
        8 => (3, "3-node second-order line"),
        9 => (6, "6-node second-order triangle"),
        10 => (9, "9-node second-order quadrilateral"),
        11 => (10, "10-node second-order tetrahedron"),
        12 => (27, "27-node second-order hexahedron"),
        13 => (18, "18-node second-order prism"),
        14 => (14, "14-node second-order pyramid"),
        15 => (1, "1-node point"),
        16 => (8, "8-node second-order quadrilateral"),
        17 => (20, "20-node second-order hexahedron"),
        18 => (15, "15-node second-order prism"),
        19 => (13, "13-node second-order pyramid"),
        20 => (9, "9-node third-order incomplete triangle"),
        21 => (10, "10-node third-order triangle"),
        22 => (12, "12-node fourth-order incomplete triangle"),
        23 => (15, "15-node fourth-order triangle"),
        24 => (15, "15-node fifth-order incomplete triangle"),
        25 => (21, "21-node fifth-order triangle"),
        26 => (4, "4-node third-order line"),
        27 => (5, "5-node fourth-order line"),
        28 => (6, "6-node fifth-order line"),
        29 => (20, "20-node third-order tetrahedron"),
        30 => (35, "35-node fourth-order tetrahedron"),
        31 => (56, "56-node fifth-order tetrahedron"),
        36 => (16, "16-node third-order quadrilateral"),
        37 => (25, "25-node fourth-order quadrilateral"),
        38 => (36, "36-node fifth-order quadrilateral"),
        _ => return None,
    })
}

/// Why flem cannot use an element type, and how to get the right one from Gmsh.
fn unsupported(kind: i32) -> (&'static str, &'static str) {
    match kind {
        2 | 9 | 20..=25 => (
            "flem needs 4-node quadrilaterals (type 3), not triangles",
            "recombine the mesh: Mesh.RecombineAll = 1 (or Recombine Surface {...}; in the \
             .geo file), with Mesh.ElementOrder = 1",
        ),
        10 | 16 | 36..=38 | 8 | 26..=28 => (
            "flem needs first-order elements (4-node quadrilaterals, 2-node lines)",
            "mesh with Mesh.ElementOrder = 1 (gmsh -order 1)",
        ),
        _ => (
            "flem is two-dimensional and reads only quadrilaterals, lines and points",
            "mesh only up to dimension 2 (gmsh -2) and put only surfaces, curves and points \
             in physical groups",
        ),
    }
}

/// Parses the sections of a `.msh` file.
pub(super) fn parse(bytes: &[u8], path: &Path) -> Result<Raw, GmshError> {
    let mut r = Reader {
        b: bytes,
        pos: 0,
        binary: false,
        size_t: 8,
        swap: false,
        path,
    };
    let first = r.next_nonempty_line();
    if first != Some(b"$MeshFormat".as_slice()) {
        return Err(r
            .error_at(
                0,
                "not a Gmsh mesh file: it does not start with `$MeshFormat`",
            )
            .help("export the mesh from Gmsh as version 4.1: gmsh -2 -format msh41 FILE.geo"));
    }
    let header_pos = r.pos;
    let header = r.line().ok_or_else(|| r.truncated("$MeshFormat"))?;
    let header = String::from_utf8_lossy(header);
    let fields: Vec<&str> = header.split_whitespace().collect();
    let [version, file_type, data_size] = fields.as_slice() else {
        return Err(r.error_at(
            header_pos,
            format!(
                "invalid $MeshFormat line `{}`: expected `version file-type data-size`",
                header.trim()
            ),
        ));
    };
    if *version != "4.1" {
        return Err(r
            .error_at(
                header_pos,
                format!("MSH format version {version}: only version 4.1 is supported"),
            )
            .help(
                "re-export the mesh as version 4.1: gmsh -2 -format msh41 FILE.geo, or \
                 Mesh.MshFileVersion = 4.1 in the .geo file",
            ));
    }
    r.binary = match *file_type {
        "0" => false,
        "1" => true,
        other => {
            return Err(r.error_at(
                header_pos,
                format!("invalid file-type `{other}` in $MeshFormat (expected 0 or 1)"),
            ))
        }
    };
    r.size_t = match *data_size {
        "8" => 8,
        "4" => 4,
        other => {
            return Err(r.error_at(
                header_pos,
                format!("unsupported data-size `{other}` in $MeshFormat (expected 8 or 4)"),
            ))
        }
    };
    if r.binary {
        let at = r.pos;
        let one = r.take(4).ok_or_else(|| r.truncated("$MeshFormat"))?;
        let one: [u8; 4] = [one[0], one[1], one[2], one[3]];
        r.swap = if u32::from_le_bytes(one) == 1 {
            false
        } else if u32::from_be_bytes(one) == 1 {
            true
        } else {
            return Err(r.error_at(
                at,
                "invalid binary $MeshFormat: the integer 1 that fixes the byte order is missing",
            ));
        };
        // The rest of the line after the integer (normally nothing).
        r.line().ok_or_else(|| r.truncated("$MeshFormat"))?;
    }
    r.expect_end("MeshFormat")?;

    let mut raw = Raw {
        binary: r.binary,
        ..Raw::default()
    };
    while let Some(line) = r.next_nonempty_line() {
        let at = r.pos.saturating_sub(line.len() + 1);
        let Some(name) = line.strip_prefix(b"$") else {
            let shown = String::from_utf8_lossy(&line[..line.len().min(40)]).into_owned();
            return Err(r.error_at(
                at,
                format!("unexpected `{shown}` between sections (expected a `$Section` line)"),
            ));
        };
        let name = String::from_utf8_lossy(name).into_owned();
        match name.as_str() {
            "PhysicalNames" => r.physical_names(&mut raw)?,
            "Entities" => r.entities(&mut raw)?,
            "Nodes" => r.nodes(&mut raw)?,
            "Elements" => r.elements(&mut raw)?,
            _ if name.starts_with("End") => {
                return Err(r.error_at(at, format!("`${name}` without its opening section")));
            }
            _ => r.skip_section(&name)?,
        }
        r.expect_end(&name)?;
    }
    Ok(raw)
}

/// A cursor over the file bytes.
struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
    binary: bool,
    size_t: usize,
    swap: bool,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    /// An error at byte offset `at` (shown as a line in ASCII files, a byte offset in
    /// binary ones).
    fn error_at(&self, at: usize, message: impl Into<String>) -> GmshError {
        let at = at.min(self.b.len());
        let location = if self.binary {
            format!("byte {at}")
        } else {
            let line = self.b[..at].iter().filter(|&&c| c == b'\n').count() + 1;
            format!("line {line}")
        };
        GmshError::new(self.path, message).at(location)
    }

    fn error(&self, message: impl Into<String>) -> GmshError {
        self.error_at(self.pos, message)
    }

    fn truncated(&self, section: &str) -> GmshError {
        self.error(format!(
            "the file ends inside `${section}`: it is truncated"
        ))
        .help("the file is incomplete (an interrupted copy or export?): write it again")
    }

    /// The next line without its `\n` (and `\r`), or `None` at the end of the file.
    fn line(&mut self) -> Option<&'a [u8]> {
        if self.pos >= self.b.len() {
            return None;
        }
        let rest = &self.b[self.pos..];
        let (line, used) = match rest.iter().position(|&c| c == b'\n') {
            Some(i) => (&rest[..i], i + 1),
            None => (rest, rest.len()),
        };
        self.pos += used;
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    }

    fn next_nonempty_line(&mut self) -> Option<&'a [u8]> {
        loop {
            let line = self.line()?;
            let trimmed = line.trim_ascii();
            if !trimmed.is_empty() {
                return Some(trimmed);
            }
        }
    }

    fn expect_end(&mut self, name: &str) -> Result<(), GmshError> {
        let at = self.pos;
        let end = format!("$End{name}");
        match self.next_nonempty_line() {
            Some(line) if line == end.as_bytes() => Ok(()),
            Some(line) => {
                let shown = String::from_utf8_lossy(&line[..line.len().min(40)]).into_owned();
                Err(self.error_at(
                    at,
                    format!(
                        "expected `{end}`, found `{shown}`: the `${name}` section has more or \
                         fewer entries than its header says"
                    ),
                ))
            }
            None => Err(self.truncated(name)),
        }
    }

    /// Moves to the `$End<name>` line of a section flem does not use.
    fn skip_section(&mut self, name: &str) -> Result<(), GmshError> {
        let end = format!("\n$End{name}");
        let rest = &self.b[self.pos.saturating_sub(1)..];
        match rest.windows(end.len()).position(|w| w == end.as_bytes()) {
            Some(i) => {
                self.pos = self.pos.saturating_sub(1) + i + 1;
                Ok(())
            }
            None => Err(self.truncated(name)),
        }
    }

    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.b.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    /// The next whitespace-separated ASCII token.
    fn token(&mut self) -> Option<&'a str> {
        while self.pos < self.b.len() && self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.b.len() && !self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return None;
        }
        std::str::from_utf8(&self.b[start..self.pos]).ok()
    }

    fn bytes<const N: usize>(&mut self, section: &str) -> Result<[u8; N], GmshError> {
        let s = self.take(N).ok_or_else(|| self.truncated(section))?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if self.swap {
            a.reverse();
        }
        Ok(a)
    }

    fn ascii<T: std::str::FromStr>(&mut self, section: &str, what: &str) -> Result<T, GmshError> {
        let at = self.pos;
        let token = self.token().ok_or_else(|| self.truncated(section))?;
        token.parse().map_err(|_| {
            let shown: String = token.chars().take(40).collect();
            self.error_at(at, format!("invalid {what} `{shown}` in `${section}`"))
        })
    }

    /// A C `int` (entity tags, dimensions, element types).
    fn int(&mut self, section: &str, what: &str) -> Result<i32, GmshError> {
        if self.binary {
            Ok(i32::from_le_bytes(self.bytes::<4>(section)?))
        } else {
            self.ascii(section, what)
        }
    }

    /// A `size_t` (counts, node and element tags).
    fn size(&mut self, section: &str, what: &str) -> Result<u64, GmshError> {
        if self.binary {
            if self.size_t == 4 {
                Ok(u32::from_le_bytes(self.bytes::<4>(section)?) as u64)
            } else {
                Ok(u64::from_le_bytes(self.bytes::<8>(section)?))
            }
        } else {
            self.ascii(section, what)
        }
    }

    fn real(&mut self, section: &str, what: &str) -> Result<f64, GmshError> {
        if self.binary {
            Ok(f64::from_le_bytes(self.bytes::<8>(section)?))
        } else {
            self.ascii(section, what)
        }
    }

    /// A count, bounded by what the rest of the file could hold (`min_bytes` per item).
    fn count(&mut self, section: &str, what: &str, min_bytes: usize) -> Result<usize, GmshError> {
        let at = self.pos;
        let n = self.size(section, what)?;
        let room = (self.b.len() - self.pos.min(self.b.len())) / min_bytes.max(1);
        match usize::try_from(n) {
            Ok(n) if n <= room => Ok(n),
            _ => Err(self.error_at(
                at,
                format!(
                    "{what} {n} in `${section}` is more than the rest of the file can hold: the \
                     file is truncated or corrupt"
                ),
            )),
        }
    }

    /// `$PhysicalNames` (always ASCII): `dim tag "name"` per line.
    fn physical_names(&mut self, raw: &mut Raw) -> Result<(), GmshError> {
        let sec = "PhysicalNames";
        let binary = std::mem::replace(&mut self.binary, false);
        let result = (|| {
            let n = self.count(sec, "number of names", 6)?;
            for _ in 0..n {
                let dim: i32 = self.ascii(sec, "dimension")?;
                let tag: i32 = self.ascii(sec, "physical tag")?;
                let at = self.pos;
                let rest = self.line().ok_or_else(|| self.truncated(sec))?;
                let rest = String::from_utf8_lossy(rest);
                let rest = rest.trim();
                let name = rest
                    .strip_prefix('"')
                    .and_then(|s| s.strip_suffix('"'))
                    .ok_or_else(|| {
                        self.error_at(
                            at,
                            format!("invalid physical name `{rest}`: expected a quoted name"),
                        )
                    })?;
                raw.names
                    .insert((dim, tag.saturating_abs()), name.to_string());
            }
            Ok(())
        })();
        self.binary = binary;
        result
    }

    /// `$Entities`: the physical tags of points, curves, surfaces and volumes.
    fn entities(&mut self, raw: &mut Raw) -> Result<(), GmshError> {
        let sec = "Entities";
        let mut counts = [0usize; 4];
        for c in &mut counts {
            *c = self.count(sec, "number of entities", 4)?;
        }
        for (dim, &n) in counts.iter().enumerate() {
            for _ in 0..n {
                let tag = self.int(sec, "entity tag")?;
                let reals = if dim == 0 { 3 } else { 6 };
                for _ in 0..reals {
                    self.real(sec, "coordinate")?;
                }
                let np = self.count(sec, "number of physical tags", 4)?;
                let mut physical = Vec::new();
                for _ in 0..np {
                    physical.push(self.int(sec, "physical tag")?.saturating_abs());
                }
                if dim > 0 {
                    let nb = self.count(sec, "number of bounding entities", 4)?;
                    for _ in 0..nb {
                        self.int(sec, "bounding entity tag")?;
                    }
                }
                raw.entities.insert((dim as i32, tag), physical);
            }
        }
        raw.has_entities = true;
        Ok(())
    }

    /// `$Nodes`: blocks of tags, then coordinates.
    fn nodes(&mut self, raw: &mut Raw) -> Result<(), GmshError> {
        let sec = "Nodes";
        let blocks = self.count(sec, "number of node blocks", 16)?;
        self.size(sec, "number of nodes")?;
        self.size(sec, "minimum node tag")?;
        self.size(sec, "maximum node tag")?;
        for _ in 0..blocks {
            let dim = self.int(sec, "entity dimension")?;
            let tag = self.int(sec, "entity tag")?;
            let parametric = self.int(sec, "parametric flag")?;
            let n = self.count(sec, "number of nodes in a block", 4)?;
            let extra = match (parametric, dim) {
                (0, _) => 0,
                (1, 0..=3) => dim as usize,
                _ => {
                    return Err(self.error(format!(
                        "invalid node block: entity dimension {dim}, parametric flag \
                         {parametric}"
                    )))
                }
            };
            let first = raw.nodes.len();
            for _ in 0..n {
                let t = self.size(sec, "node tag")?;
                raw.nodes.push((t, [0.0; 3]));
            }
            for i in 0..n {
                let mut x = [0.0; 3];
                for v in &mut x {
                    *v = self.real(sec, "coordinate")?;
                }
                for _ in 0..extra {
                    self.real(sec, "parametric coordinate")?;
                }
                raw.nodes[first + i].1 = x;
            }
            if dim == 0 {
                raw.point_nodes
                    .entry(tag)
                    .or_default()
                    .extend(raw.nodes[first..].iter().map(|n| n.0));
            }
        }
        raw.has_nodes = true;
        Ok(())
    }

    /// `$Elements`: points, lines and quadrilaterals are kept; any other type is an error.
    fn elements(&mut self, raw: &mut Raw) -> Result<(), GmshError> {
        let sec = "Elements";
        let blocks = self.count(sec, "number of element blocks", 16)?;
        self.size(sec, "number of elements")?;
        self.size(sec, "minimum element tag")?;
        self.size(sec, "maximum element tag")?;
        for _ in 0..blocks {
            let dim = self.int(sec, "entity dimension")?;
            let tag = self.int(sec, "entity tag")?;
            let kind_at = self.pos;
            let kind = self.int(sec, "element type")?;
            let n = self.count(sec, "number of elements in a block", 8)?;
            let Some((per, description)) = element_type(kind) else {
                return Err(self
                    .error_at(
                        kind_at,
                        format!(
                            "unknown element type {kind} (entity of dimension {dim}, tag {tag})"
                        ),
                    )
                    .help("flem reads quadrilaterals (type 3), lines (type 1) and points (15)"));
            };
            if !matches!(kind, 1 | 3 | 15) {
                let element = if n > 0 {
                    format!("element {}", self.size(sec, "element tag")?)
                } else {
                    "an empty block".to_string()
                };
                let (why, fix) = unsupported(kind);
                return Err(self
                    .error_at(
                        kind_at,
                        format!(
                            "{element} on {} {tag} is a {description} (type {kind}): {why}",
                            entity_word(dim)
                        ),
                    )
                    .help(fix));
            }
            let mut block = Block {
                entity: (dim, tag),
                kind,
                ..Block::default()
            };
            for _ in 0..n {
                block.tags.push(self.size(sec, "element tag")?);
                for _ in 0..per {
                    block.nodes.push(self.size(sec, "node tag")?);
                }
            }
            raw.blocks.push(block);
        }
        raw.has_elements = true;
        Ok(())
    }
}

/// `point`, `curve`, `surface` or `volume`.
pub(super) fn entity_word(dim: i32) -> &'static str {
    match dim {
        0 => "point",
        1 => "curve",
        2 => "surface",
        3 => "volume",
        _ => "entity",
    }
}
