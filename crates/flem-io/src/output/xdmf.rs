//! The XDMF 3 index written beside the HDF5 output, so that ParaView (Xdmf3
//! reader) and meshio (`meshio.xdmf.TimeSeriesReader`) open the run as a time
//! series. The index holds no data, only references into the `.h5` file.
//!
//! # What is written
//!
//! `<name>.xdmf` beside `<name>.h5`, referencing it by its file name (so the
//! pair can be moved together):
//!
//! ```text
//! <Xdmf Version="3.0">
//!   <Domain>
//!     <Grid Name="flem" GridType="Collection" CollectionType="Temporal">
//!       <Grid Name="frame_000000" GridType="Uniform">      one per frame
//!         <Time Value="..."/>
//!         <Topology TopologyType="Quadrilateral" NumberOfElements="n_elements">
//!           DataItem -> run.h5:/mesh/element_nodes          UInt 4, [n_elements 4]
//!         <Geometry GeometryType="XY">
//!           DataItem -> run.h5:/frames/000000/position      Float 8, [n_element_nodes 2]
//!         <Attribute Name=".." AttributeType=".." Center="Node"|"Cell">
//!           DataItem -> run.h5:/frames/000000/<field>
//!         ...
//! ```
//!
//! * The mesh is drawn over element nodes, so elements that have separated
//!   show as separate quadrilaterals; the geometry is the current `position`.
//! * Every Node- and Cell-centred field gets an `Attribute`, `position`
//!   included (meshio's `TimeSeriesReader` reads the geometry of the first
//!   grid only, so the moving positions are available to it as point data).
//!   `Other` fields (tables such as contacts) are left out.
//! * `AttributeType` follows the component count: 1 `Scalar`, 6 `Tensor6`,
//!   9 `Tensor`, anything else `Vector`, including the 2-component XY vectors
//!   and the 4-component stress (sxx, syy, sxy, szz). ParaView's Xdmf3 reader
//!   takes the number of components from the data (values / rows) whatever
//!   the type, so vectors arrive with 2 components and stress with 4 (for
//!   glyphs, which want 3, use the Calculator:
//!   `displacement_X*iHat + displacement_Y*jHat`). ParaView's legacy "XDMF
//!   Reader" (VTK's Xdmf2 `vtkXdmfReader`, checked with VTK 9.7) pads 2-component
//!   vectors to 3 (x, y, 0), reads a 4-component `Vector` correctly (with a
//!   harmless "Can not set attribute Vectors" warning), but misreads `Matrix`
//!   (one tuple of 8 values for 2 elements), which is why stress is not
//!   written as a `Matrix`. meshio ignores `AttributeType` and reads each
//!   dataset with its own shape.
//! * Number types: `Float` 8 (f64), `UInt` 4 (u32), `UChar` 1 (u8), `Int` 8
//!   (i64).
//!
//! The writer writes the whole index once, at the first frame, by writing
//! `<name>.xdmf.tmp` and renaming it over `<name>.xdmf`; after that it
//! extends the index in place, writing each new frame's grid and the closing
//! tags over the old closing tags in one write, so that a frame costs the
//! same whatever the number of frames before it (rewriting the whole index,
//! about 2 kB a frame, cost 20 MB a frame at frame 10 000). A reader finds a
//! complete index of committed frames, except one that reads the index
//! during that write (it sees part of the new grid: read it again). If the
//! index on disk is not the length the writer left it (removed, replaced or
//! cut), or a write fails, the next frame writes it whole again. The index is
//! not `fsync`ed: it can always be rebuilt from the `.h5` file with
//! [`XdmfDescription::from_reader`] and [`write_xdmf`].

use std::fmt::Write as _;
use std::io::{Seek as _, SeekFrom, Write as _};
use std::path::{Path, PathBuf};

use super::names::{frame_group_path, tmp_path};
use super::{Center, OutputError, ValueType};

/// One field listed in a grid of the index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct XdmfField {
    /// Dataset name inside the frame group.
    pub name: String,
    /// Node or Cell (Other fields are not listed).
    pub center: Center,
    /// Values per row.
    pub components: usize,
    /// Element type of the dataset.
    pub value_type: ValueType,
}

/// One frame of the index.
#[derive(Clone, Debug, PartialEq)]
pub struct XdmfFrame {
    /// Frame index (the group `/frames/NNNNNN`).
    pub index: u64,
    /// Time of the frame, s.
    pub time: f64,
    /// The frame's fields; must include `position` (Node, f64, 2 components).
    pub fields: Vec<XdmfField>,
}

/// Everything the index needs besides the `.h5` file name
/// ([`XdmfDescription::from_reader`], beside the reader, builds it from a
/// file).
#[derive(Clone, Debug, PartialEq)]
pub struct XdmfDescription {
    /// Number of elements of the mesh.
    pub n_elements: usize,
    /// Number of element nodes of the mesh.
    pub n_element_nodes: usize,
    /// The frames, in order.
    pub frames: Vec<XdmfFrame>,
}

/// The `.xdmf` path beside an `.h5` file: same name, extension `xdmf`.
pub fn xdmf_path_for(h5_path: &Path) -> PathBuf {
    h5_path.with_extension("xdmf")
}

/// Writes the index of `desc` to `<name>.xdmf` beside `h5_path` (atomically:
/// `<name>.xdmf.tmp`, then a rename) and returns its path.
pub fn write_xdmf(h5_path: &Path, desc: &XdmfDescription) -> Result<PathBuf, OutputError> {
    let mut doc =
        XdmfDocument::new(h5_path, desc.n_elements, desc.n_element_nodes).map_err(|reason| {
            OutputError::InvalidData {
                path: h5_path.to_path_buf(),
                object: "XDMF index".into(),
                message: reason,
            }
        })?;
    for frame in &desc.frames {
        if !frame
            .fields
            .iter()
            .any(|f| f.name == "position" && f.center == Center::Node && f.components == 2)
        {
            return Err(OutputError::InvalidData {
                path: h5_path.to_path_buf(),
                object: format!("XDMF index, frame {}", frame.index),
                message: "the frame has no node field `position` with 2 components".into(),
            });
        }
        doc.push_frame(frame);
    }
    doc.write_always()?;
    Ok(doc.xdmf_path)
}

/// The index being maintained by the writer: the rendered grids are kept (for
/// a whole write), and each write after the first extends the index on disk
/// by the new grids only (see the module docs).
#[derive(Debug)]
pub(crate) struct XdmfDocument {
    enabled: bool,
    xdmf_path: PathBuf,
    /// XML-escaped file name of the `.h5` file.
    h5_name: String,
    n_elements: usize,
    n_element_nodes: usize,
    /// Rendered `<Grid>` elements of the frames so far.
    body: String,
    n_frames: u64,
    /// The index on disk while it is extended in place; `None` until the
    /// first whole write and after a failed write, so that the next one
    /// writes it whole.
    on_disk: Option<OnDisk>,
}

/// The index file the writer extends, and how much of `body` it holds.
#[derive(Debug)]
struct OnDisk {
    file: std::fs::File,
    body_len: usize,
}

const HEAD: &str = concat!(
    "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n",
    "<Xdmf Version=\"3.0\">\n",
    "  <Domain>\n",
    "    <Grid Name=\"flem\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
);

const TAIL: &str = "    </Grid>\n  </Domain>\n</Xdmf>\n";

impl XdmfDocument {
    /// An index for `h5_path`; fails if the file name cannot be referenced
    /// from XDMF.
    pub(crate) fn new(
        h5_path: &Path,
        n_elements: usize,
        n_element_nodes: usize,
    ) -> Result<XdmfDocument, String> {
        let Some(name) = h5_path.file_name().and_then(|n| n.to_str()) else {
            return Err("the file name is not valid UTF-8, so XDMF cannot reference it".into());
        };
        if name.contains(':') {
            return Err("the file name contains `:`, which XDMF HDF references cannot hold".into());
        }
        Ok(XdmfDocument {
            enabled: true,
            xdmf_path: xdmf_path_for(h5_path),
            h5_name: escape(name),
            n_elements,
            n_element_nodes,
            body: String::new(),
            n_frames: 0,
            on_disk: None,
        })
    }

    /// An index that is never written.
    pub(crate) fn disabled() -> XdmfDocument {
        XdmfDocument {
            enabled: false,
            xdmf_path: PathBuf::new(),
            h5_name: String::new(),
            n_elements: 0,
            n_element_nodes: 0,
            body: String::new(),
            n_frames: 0,
            on_disk: None,
        }
    }

    /// Adds a frame's grid.
    pub(crate) fn push_frame(&mut self, frame: &XdmfFrame) {
        if !self.enabled {
            return;
        }
        let group = frame_group_path(frame.index);
        let b = &mut self.body;
        let h5 = &self.h5_name;
        let ne = self.n_elements;
        let nn = self.n_element_nodes;
        // Writing to a String cannot fail.
        let _ = writeln!(
            b,
            "      <Grid Name=\"frame_{:06}\" GridType=\"Uniform\">",
            frame.index
        );
        let _ = writeln!(b, "        <Time Value=\"{:?}\"/>", frame.time);
        let _ = writeln!(
            b,
            "        <Topology TopologyType=\"Quadrilateral\" NumberOfElements=\"{ne}\">"
        );
        let _ = writeln!(
            b,
            "          <DataItem DataType=\"UInt\" Precision=\"4\" Dimensions=\"{ne} 4\" \
             Format=\"HDF\">{h5}:/mesh/element_nodes</DataItem>"
        );
        let _ = writeln!(b, "        </Topology>");
        let _ = writeln!(b, "        <Geometry GeometryType=\"XY\">");
        let _ = writeln!(
            b,
            "          <DataItem DataType=\"Float\" Precision=\"8\" Dimensions=\"{nn} 2\" \
             Format=\"HDF\">{h5}:/{group}/position</DataItem>"
        );
        let _ = writeln!(b, "        </Geometry>");
        for field in &frame.fields {
            let (center, rows) = match field.center {
                Center::Node => ("Node", nn),
                Center::Cell => ("Cell", ne),
                Center::Other => continue,
            };
            // See the module docs: "Vector" is the one type both ParaView
            // readers take for any number of components.
            let kind = match field.components {
                1 => "Scalar",
                6 => "Tensor6",
                9 => "Tensor",
                _ => "Vector",
            };
            let (data_type, precision) = match field.value_type {
                ValueType::F64 => ("Float", 8),
                ValueType::U32 => ("UInt", 4),
                ValueType::U8 => ("UChar", 1),
                ValueType::I64 => ("Int", 8),
            };
            let dims = if field.components == 1 {
                format!("{rows}")
            } else {
                format!("{rows} {}", field.components)
            };
            let name = escape(&field.name);
            let _ = writeln!(
                b,
                "        <Attribute Name=\"{name}\" AttributeType=\"{kind}\" Center=\"{center}\">"
            );
            let _ = writeln!(
                b,
                "          <DataItem DataType=\"{data_type}\" Precision=\"{precision}\" \
                 Dimensions=\"{dims}\" Format=\"HDF\">{h5}:/{group}/{name}</DataItem>"
            );
            let _ = writeln!(b, "        </Attribute>");
        }
        let _ = writeln!(b, "      </Grid>");
        self.n_frames += 1;
    }

    /// The whole XML text.
    pub(crate) fn to_xml(&self) -> String {
        let mut s = String::with_capacity(HEAD.len() + self.body.len() + TAIL.len());
        s.push_str(HEAD);
        s.push_str(&self.body);
        s.push_str(TAIL);
        s
    }

    /// Brings the index on disk up to date if enabled and it lists at least
    /// one frame (an empty temporal collection trips up readers): in place
    /// when the file is as the last write left it, else whole (see the module
    /// docs).
    pub(crate) fn write(&mut self) -> Result<(), OutputError> {
        if !self.enabled || self.n_frames == 0 {
            return Ok(());
        }
        if let Some(on_disk) = self.on_disk.take() {
            if let Ok(on_disk) = self.extend(on_disk) {
                self.on_disk = Some(on_disk);
                return Ok(());
            }
        }
        self.write_always()?;
        // Without a handle the next frame writes the index whole again, which
        // is slower but as correct.
        self.on_disk = std::fs::OpenOptions::new()
            .write(true)
            .open(&self.xdmf_path)
            .ok()
            .map(|file| OnDisk {
                file,
                body_len: self.body.len(),
            });
        Ok(())
    }

    /// Writes the grids added since the last write and the closing tags
    /// over the old closing tags, in one write. Fails, leaving the caller to
    /// write the whole index, when the file is not the length the last
    /// write left (someone removed, replaced or cut it).
    fn extend(&self, mut on_disk: OnDisk) -> std::io::Result<OnDisk> {
        let expected = (HEAD.len() + on_disk.body_len + TAIL.len()) as u64;
        if std::fs::metadata(&self.xdmf_path)?.len() != expected
            || on_disk.file.metadata()?.len() != expected
        {
            return Err(std::io::ErrorKind::InvalidData.into());
        }
        let new = &self.body[on_disk.body_len..];
        let mut bytes = Vec::with_capacity(new.len() + TAIL.len());
        bytes.extend_from_slice(new.as_bytes());
        bytes.extend_from_slice(TAIL.as_bytes());
        on_disk
            .file
            .seek(SeekFrom::Start((HEAD.len() + on_disk.body_len) as u64))?;
        on_disk.file.write_all(&bytes)?;
        on_disk.body_len = self.body.len();
        Ok(on_disk)
    }

    fn write_always(&self) -> Result<(), OutputError> {
        let tmp = tmp_path(&self.xdmf_path);
        let xdmf_error = |path: &Path, source| OutputError::Xdmf {
            path: path.to_path_buf(),
            source,
        };
        std::fs::write(&tmp, self.to_xml()).map_err(|e| xdmf_error(&tmp, e))?;
        std::fs::rename(&tmp, &self.xdmf_path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            xdmf_error(&self.xdmf_path, e)
        })
    }
}

/// Escapes the five XML special characters.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::h5::{H5Reader, H5Writer, WriterOptions, XdmfUpdate};
    use crate::output::test_support::{header, SampleFrame, SampleMesh};

    /// The text between `start` and the next `end` after each occurrence of
    /// `start`.
    fn all_between<'a>(s: &'a str, start: &str, end: &str) -> Vec<&'a str> {
        let mut out = Vec::new();
        let mut rest = s;
        while let Some(i) = rest.find(start) {
            let after = &rest[i + start.len()..];
            let j = after.find(end).expect("unterminated");
            out.push(&after[..j]);
            rest = &after[j..];
        }
        out
    }

    fn check_index(xml: &str, h5: &Path, times: &[f64]) {
        assert!(xml.contains("<Xdmf Version=\"3.0\">"));
        assert_eq!(
            xml.matches("<Grid Name=\"flem\" GridType=\"Collection\" CollectionType=\"Temporal\">")
                .count(),
            1
        );
        assert_eq!(xml.matches("GridType=\"Uniform\"").count(), times.len());
        let read_times: Vec<f64> = all_between(xml, "<Time Value=\"", "\"")
            .iter()
            .map(|t| t.parse().unwrap())
            .collect();
        assert_eq!(read_times, times);
        assert_eq!(
            xml.matches("TopologyType=\"Quadrilateral\" NumberOfElements=\"2\"")
                .count(),
            times.len()
        );
        // Every referenced dataset exists, with the declared dimensions.
        let file = hdf5_pure::File::open(h5).unwrap();
        let items = all_between(xml, "<DataItem ", "</DataItem>");
        assert!(!items.is_empty());
        for item in items {
            let dims: Vec<u64> = all_between(item, "Dimensions=\"", "\"")[0]
                .split(' ')
                .map(|d| d.parse().unwrap())
                .collect();
            let reference = item.rsplit('>').next().unwrap();
            let (file_name, object) = reference.split_once(':').unwrap();
            assert_eq!(file_name, "run.h5");
            let ds = file
                .dataset(object)
                .unwrap_or_else(|e| panic!("{object}: {e}"));
            assert_eq!(ds.shape().unwrap(), dims, "{object}");
        }
        // Tables are not listed; everything else is.
        assert!(!xml.contains("contacts"));
        for name in [
            "position",
            "displacement",
            "velocity",
            "stress",
            "group",
            "separated",
            "plastic_strain",
        ] {
            assert_eq!(
                xml.matches(&format!("<Attribute Name=\"{name}\"")).count(),
                times.len(),
                "{name}"
            );
        }
        assert!(
            xml.contains("<Attribute Name=\"stress\" AttributeType=\"Vector\" Center=\"Cell\">")
        );
        assert!(xml.contains(
            "<Attribute Name=\"displacement\" AttributeType=\"Vector\" Center=\"Node\">"
        ));
        assert!(xml.contains("DataType=\"UChar\" Precision=\"1\" Dimensions=\"8\""));
        assert!(xml.contains("DataType=\"UInt\" Precision=\"4\" Dimensions=\"2 4\""));
    }

    #[test]
    fn index_is_rewritten_after_every_frame() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let xdmf = dir.path().join("run.xdmf");
        std::fs::write(&xdmf, "stale").unwrap();
        let mesh = SampleMesh::new();
        let mut writer = H5Writer::create(&path, &header(), &mesh.data(&[])).unwrap();
        assert!(!xdmf.exists(), "a stale index must be removed at creation");
        let mut times = Vec::new();
        for k in 0..3 {
            let f = SampleFrame::new(k, &mesh.reference_position);
            let fields = f.fields();
            writer.write_frame(&f.data(&fields)).unwrap();
            times.push(f.time);
            let xml = std::fs::read_to_string(&xdmf).unwrap();
            check_index(&xml, &path, &times);
            // Extended in place, it is the text a whole write makes.
            assert_eq!(xml, writer_xml(&path));
            assert!(!dir.path().join("run.xdmf.tmp").exists());
        }
        writer.close().unwrap();

        // Rebuilding the index from the file gives the same text.
        let written = std::fs::read_to_string(&xdmf).unwrap();
        std::fs::remove_file(&xdmf).unwrap();
        let reader = H5Reader::open(&path).unwrap();
        let desc = XdmfDescription::from_reader(&reader).unwrap();
        assert_eq!(desc.frames.len(), 3);
        assert_eq!(write_xdmf(&path, &desc).unwrap(), xdmf);
        assert_eq!(std::fs::read_to_string(&xdmf).unwrap(), written);
    }

    #[test]
    fn index_removed_or_cut_during_the_run_is_written_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let xdmf = dir.path().join("run.xdmf");
        let mesh = SampleMesh::new();
        let mut writer = H5Writer::create(&path, &header(), &mesh.data(&[])).unwrap();
        let mut times = Vec::new();
        for k in 0..5 {
            match k {
                2 => std::fs::remove_file(&xdmf).unwrap(),
                // Cut inside the last grid: a reader or a tool touched it.
                3 => {
                    let f = std::fs::OpenOptions::new().write(true).open(&xdmf).unwrap();
                    f.set_len(f.metadata().unwrap().len() - 40).unwrap();
                }
                // Replaced by a file of another length.
                4 => std::fs::write(&xdmf, "<Xdmf/>").unwrap(),
                _ => {}
            }
            let f = SampleFrame::new(k, &mesh.reference_position);
            let fields = f.fields();
            writer.write_frame(&f.data(&fields)).unwrap();
            times.push(f.time);
            let xml = std::fs::read_to_string(&xdmf).unwrap();
            check_index(&xml, &path, &times);
            assert_eq!(xml, writer_xml(&path));
        }
        writer.close().unwrap();
    }

    /// The index [`write_xdmf`] makes afresh from the file.
    fn writer_xml(h5: &Path) -> String {
        let reader = H5Reader::open(h5).unwrap();
        let desc = XdmfDescription::from_reader(&reader).unwrap();
        let mut doc = XdmfDocument::new(h5, desc.n_elements, desc.n_element_nodes).unwrap();
        for frame in &desc.frames {
            doc.push_frame(frame);
        }
        doc.to_xml()
    }

    #[test]
    fn index_on_close_and_never() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = SampleMesh::new();
        for (mode, expect) in [(XdmfUpdate::OnClose, true), (XdmfUpdate::Never, false)] {
            let path = dir.path().join("run.h5");
            let options = WriterOptions {
                xdmf: mode,
                ..WriterOptions::default()
            };
            let mut writer =
                H5Writer::create_with_options(&path, &header(), &mesh.data(&[]), options).unwrap();
            let f = SampleFrame::new(0, &mesh.reference_position);
            let fields = f.fields();
            writer.write_frame(&f.data(&fields)).unwrap();
            assert!(!dir.path().join("run.xdmf").exists());
            writer.close().unwrap();
            assert_eq!(dir.path().join("run.xdmf").exists(), expect, "{mode:?}");
            if expect {
                let xml = std::fs::read_to_string(dir.path().join("run.xdmf")).unwrap();
                check_index(&xml, &path, &[0.0]);
            }
        }
    }

    #[test]
    fn names_are_escaped_and_colons_refused() {
        assert_eq!(escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
        let desc = XdmfDescription {
            n_elements: 1,
            n_element_nodes: 4,
            frames: vec![],
        };
        let err = write_xdmf(Path::new("a:b.h5"), &desc).unwrap_err();
        assert!(err.to_string().contains("`:`"), "{err}");
        let desc = XdmfDescription {
            frames: vec![XdmfFrame {
                index: 0,
                time: 0.0,
                fields: vec![],
            }],
            ..desc
        };
        let dir = tempfile::tempdir().unwrap();
        let err = write_xdmf(&dir.path().join("x.h5"), &desc).unwrap_err();
        assert!(
            err.to_string().contains("no node field `position`"),
            "{err}"
        );
    }

    /// Writes a sample output (with an `.xdmf`) for `scripts/check_output.py`:
    ///
    /// ```text
    /// FLEM_OUTPUT_SAMPLE=/tmp/sample.h5 cargo test -p flem-io --lib \
    ///     output::xdmf::tests::write_sample_for_check_script -- --ignored
    /// python3 scripts/check_output.py /tmp/sample.h5
    /// ```
    #[test]
    #[ignore = "writes a sample file to $FLEM_OUTPUT_SAMPLE"]
    fn write_sample_for_check_script() {
        let path = PathBuf::from(
            std::env::var("FLEM_OUTPUT_SAMPLE").expect("set FLEM_OUTPUT_SAMPLE to an .h5 path"),
        );
        let mesh = SampleMesh::new();
        let extra = [Field::cell("density", 1, FieldValues::F64(&mesh.density))];
        let mut writer = H5Writer::create(&path, &header(), &mesh.data(&extra)).unwrap();
        for k in 0..5 {
            let f = SampleFrame::new(k, &mesh.reference_position);
            let fields = f.fields();
            writer.write_frame(&f.data(&fields)).unwrap();
            writer
                .append_series("history/energy", FieldValues::F64(&[k as f64 * 0.1]))
                .unwrap();
        }
        writer.close().unwrap();
        println!(
            "wrote {} and {}",
            path.display(),
            xdmf_path_for(&path).display()
        );
    }

    use crate::output::{Field, FieldValues};
}
