//! Node geometry in the hub frame: `geometry.csv` rows and VTK PolyData snapshots for
//! ParaView (`.vtp` per snapshot plus a `.pvd` collection).

use crate::hub::{self, attitude};
use crate::system::Model;
use crate::tether::element::{self, Dofs, Geometry};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// One node as written: hub-frame position (relative to the hub centre), material
/// coordinate, and the tension carried at the node (mean of the adjacent elements).
#[derive(Debug, Clone, Copy)]
pub struct NodeOut {
    pub tether: usize,
    pub node: usize,
    pub x: Vector3<f64>,
    pub p: f64,
    pub tension: f64,
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

/// Every node of every tether, in the hub frame (`hub_frame`) or in the Encke frame.
pub fn nodes(model: &Model, z: &[f64], hub_frame: bool) -> Vec<NodeOut> {
    let tg2b = attitude(&v3(&z[hub::ATT..])).transpose();
    let xs = v3(&z[hub::POS..]);
    let mut out = Vec::new();
    for (j, tether) in model.tethers.iter().enumerate() {
        let tensions: Vec<f64> = (0..tether.elements())
            .map(|e| {
                let a = model.node(j, e);
                let q = Dofs::from_fn(|i, _| if i < 4 { z[a + i] } else { z[a + 4 + i] });
                let v = Dofs::from_fn(|i, _| if i < 4 { z[a + 4 + i] } else { z[a + 8 + i] });
                element::tension(&tether.section, &Geometry::new(&q), &v)
            })
            .collect();
        for i in 0..tether.nodes() {
            let b = model.node(j, i);
            let x = v3(&z[b..]);
            let left = i.checked_sub(1).map(|e| tensions[e]);
            let right = tensions.get(i).copied();
            let tension = match (left, right) {
                (Some(l), Some(r)) => 0.5 * (l + r),
                (Some(t), None) | (None, Some(t)) => t,
                (None, None) => 0.0,
            };
            out.push(NodeOut {
                tether: j + 1,
                node: i + 1,
                x: if hub_frame { tg2b * (x - xs) } else { x },
                p: z[b + 3],
                tension,
            });
        }
    }
    out
}

/// Points per hub rim circle in the VTK snapshots.
const RIM_POINTS: usize = 32;

/// The hub drawn as polylines: its two rim circles (radius, at +-height/2) and its body axes
/// from the centre (x and y to the rim, z to the top), in the hub frame (`hub_frame`) or the
/// Encke frame.
pub fn hub_outline(model: &Model, z: &[f64], hub_frame: bool) -> Vec<Vec<Vector3<f64>>> {
    let (r, h) = (model.hub.radius, model.hub.height);
    let tb2g = attitude(&v3(&z[hub::ATT..]));
    let xs = v3(&z[hub::POS..]);
    let place = |p: Vector3<f64>| if hub_frame { p } else { xs + tb2g * p };
    let mut lines: Vec<Vec<Vector3<f64>>> = [-0.5 * h, 0.5 * h]
        .iter()
        .map(|&zc| {
            (0..=RIM_POINTS)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / RIM_POINTS as f64;
                    place(Vector3::new(r * a.cos(), r * a.sin(), zc))
                })
                .collect()
        })
        .collect();
    for axis in [Vector3::x() * r, Vector3::y() * r, Vector3::z() * (0.5 * h)] {
        lines.push(vec![place(Vector3::zeros()), place(axis)]);
    }
    lines
}

/// `geometry.csv` rows of one snapshot (hub frame), newline-terminated.
pub fn csv_rows(t: f64, nodes: &[NodeOut]) -> String {
    let mut s = String::new();
    for n in nodes {
        let _ = writeln!(
            s,
            "{t:?},{},{},{:e},{:e},{:e},{},{:e}",
            n.tether, n.node, n.x.x, n.x.y, n.x.z, n.p, n.tension
        );
    }
    s
}

/// A VTK XML PolyData file. Piece 1: each tether a polyline, each remote unit (the last node
/// of its tether) also a vertex; point data tension, material coordinate and tether number.
/// Piece 2: the hub outline ([`hub_outline`]), with the same arrays (zero, tether 0). Field
/// data TIME.
pub fn vtp(t: f64, nodes: &[NodeOut], hub: &[Vec<Vector3<f64>>]) -> String {
    let mut w = Vtp::Ascii(String::new());
    polydata(&mut w, t, nodes, hub);
    match w {
        Vtp::Ascii(s) => s,
        Vtp::Appended { .. } => unreachable!("built as text"),
    }
}

/// [`vtp`] with its data arrays as raw binary appended data: the bytes of
/// `appended(&vtp(..))`, written directly (no text to format and parse back: 1700 nodes in
/// about a twentieth of the time).
pub fn vtp_appended(t: f64, nodes: &[NodeOut], hub: &[Vec<Vector3<f64>>]) -> Vec<u8> {
    let mut w = Vtp::Appended {
        head: String::new(),
        blob: Vec::new(),
    };
    polydata(&mut w, t, nodes, hub);
    let Vtp::Appended { head, blob } = w else {
        unreachable!("built as appended data")
    };
    let close = head.rfind("</VTKFile>").unwrap_or(head.len());
    let mut out = Vec::with_capacity(head.len() + blob.len() + 64);
    out.extend_from_slice(&head.as_bytes()[..close]);
    out.extend_from_slice(b"<AppendedData encoding=\"raw\">_");
    out.extend_from_slice(&blob);
    out.extend_from_slice(b"</AppendedData>\n");
    out.extend_from_slice(&head.as_bytes()[close..]);
    out
}

/// A snapshot being written: XML text with its arrays inline, or the XML head and the
/// appended binary block its arrays point into.
enum Vtp {
    Ascii(String),
    Appended { head: String, blob: Vec<u8> },
}

/// How one value of a `Float64` array is written as text.
#[derive(Clone, Copy)]
enum Text {
    /// `{:e}`, each after a space.
    Exp,
    /// `{}`, each after a space.
    Plain,
    /// `{}`, the one value alone (TIME).
    Bare,
}

impl Vtp {
    fn text(&mut self) -> &mut String {
        match self {
            Vtp::Ascii(s) => s,
            Vtp::Appended { head, .. } => head,
        }
    }

    /// The start of an array (`attrs`: its type, name, components), with the offset of its
    /// data when appended.
    fn open(&mut self, attrs: &str) {
        match self {
            Vtp::Ascii(s) => {
                let _ = write!(s, r#"<DataArray {attrs} format="ascii">"#);
            }
            Vtp::Appended { head, blob } => {
                let _ = write!(
                    head,
                    r#"<DataArray {attrs} format="appended" offset="{}"/>"#,
                    blob.len()
                );
            }
        }
    }

    fn close(&mut self) {
        if let Vtp::Ascii(s) = self {
            s.push_str("</DataArray>");
        }
    }

    /// A `Float64` array (`attrs` without its type).
    fn f64s(&mut self, attrs: &str, text: Text, values: impl ExactSizeIterator<Item = f64>) {
        self.open(&format!(r#"type="Float64" {attrs}"#));
        match self {
            Vtp::Ascii(s) => {
                for v in values {
                    let _ = match text {
                        Text::Exp => write!(s, " {v:e}"),
                        Text::Plain => write!(s, " {v}"),
                        Text::Bare => write!(s, "{v}"),
                    };
                }
            }
            Vtp::Appended { blob, .. } => {
                blob.extend_from_slice(&((values.len() * 8) as u32).to_le_bytes());
                for v in values {
                    blob.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        self.close();
    }

    /// An `Int32` array (`attrs` without its type).
    fn i32s(&mut self, attrs: &str, values: impl ExactSizeIterator<Item = usize>) {
        self.open(&format!(r#"type="Int32" {attrs}"#));
        match self {
            Vtp::Ascii(s) => {
                for v in values {
                    let _ = write!(s, " {v}");
                }
            }
            Vtp::Appended { blob, .. } => {
                blob.extend_from_slice(&((values.len() * 4) as u32).to_le_bytes());
                for v in values {
                    let v = i32::try_from(v).unwrap_or(i32::MAX);
                    blob.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        self.close();
    }
}

fn polydata(w: &mut Vtp, t: f64, nodes: &[NodeOut], hub: &[Vec<Vector3<f64>>]) {
    let tethers = nodes.iter().map(|n| n.tether).max().unwrap_or(0);
    let s = w.text();
    let _ = writeln!(s, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(
        s,
        r#"<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">"#
    );
    let _ = writeln!(s, "<PolyData>");
    s.push_str("<FieldData>");
    w.f64s(
        r#"Name="TIME" NumberOfTuples="1""#,
        Text::Bare,
        std::iter::once(t),
    );
    let _ = writeln!(w.text(), "</FieldData>");
    // The remote units: the last node of each tether.
    let tips: Vec<usize> = (0..nodes.len())
        .filter(|&i| nodes.get(i + 1).is_none_or(|m| m.tether != nodes[i].tether))
        .collect();
    let _ = writeln!(
        w.text(),
        r#"<Piece NumberOfPoints="{}" NumberOfVerts="{}" NumberOfLines="{tethers}">"#,
        nodes.len(),
        tips.len()
    );
    let _ = writeln!(w.text(), r#"<PointData Scalars="tension_n">"#);
    w.f64s(
        r#"Name="tension_n""#,
        Text::Exp,
        nodes.iter().map(|n| n.tension),
    );
    w.text().push('\n');
    w.f64s(
        r#"Name="material_coordinate_m""#,
        Text::Plain,
        nodes.iter().map(|n| n.p),
    );
    w.text().push('\n');
    w.i32s(r#"Name="tether""#, nodes.iter().map(|n| n.tether));
    w.text().push_str("\n</PointData>\n<Points>");
    w.f64s(
        r#"NumberOfComponents="3""#,
        Text::Exp,
        nodes
            .iter()
            .flat_map(|n| [n.x.x, n.x.y, n.x.z])
            .collect::<Vec<_>>()
            .into_iter(),
    );
    w.text().push_str("</Points>\n<Verts>");
    w.i32s(r#"Name="connectivity""#, tips.iter().copied());
    w.i32s(r#"Name="offsets""#, 1..tips.len() + 1);
    w.text().push_str("</Verts>\n<Lines>");
    w.i32s(r#"Name="connectivity""#, 0..nodes.len());
    w.text().push('\n');
    w.i32s(
        r#"Name="offsets""#,
        tips.iter().map(|i| i + 1).collect::<Vec<_>>().into_iter(),
    );
    w.text().push_str("</Lines>\n</Piece>\n");
    hub_piece(w, hub);
    let _ = writeln!(w.text(), "</PolyData>\n</VTKFile>");
}

/// The hub outline as a second piece of polylines.
fn hub_piece(w: &mut Vtp, lines: &[Vec<Vector3<f64>>]) {
    let n: usize = lines.iter().map(Vec::len).sum();
    let _ = writeln!(
        w.text(),
        r#"<Piece NumberOfPoints="{n}" NumberOfLines="{}">"#,
        lines.len()
    );
    let _ = writeln!(w.text(), r#"<PointData Scalars="tension_n">"#);
    // Zeros, written as the tethers' arrays write them ("0e0", "0").
    w.f64s(
        r#"Name="tension_n""#,
        Text::Exp,
        std::iter::repeat_n(0.0, n),
    );
    w.text().push('\n');
    w.f64s(
        r#"Name="material_coordinate_m""#,
        Text::Plain,
        std::iter::repeat_n(0.0, n),
    );
    w.text().push('\n');
    w.i32s(r#"Name="tether""#, std::iter::repeat_n(0, n));
    w.text().push_str("\n</PointData>\n<Points>");
    w.f64s(
        r#"NumberOfComponents="3""#,
        Text::Exp,
        lines
            .iter()
            .flatten()
            .flat_map(|p| [p.x, p.y, p.z])
            .collect::<Vec<_>>()
            .into_iter(),
    );
    w.text().push_str("</Points>\n<Lines>");
    w.i32s(r#"Name="connectivity""#, 0..n);
    let mut end = 0;
    let offsets: Vec<usize> = lines
        .iter()
        .map(|l| {
            end += l.len();
            end
        })
        .collect();
    w.i32s(r#"Name="offsets""#, offsets.into_iter());
    w.text().push_str("</Lines>\n</Piece>\n");
}

/// The same file with every `format="ascii"` data array moved into a raw binary
/// `<AppendedData>` block (little-endian, each array preceded by its byte count as UInt32),
/// which ParaView reads without parsing text.
pub fn appended(xml: &str) -> Vec<u8> {
    const OPEN: &str = "<DataArray ";
    let mut head = String::with_capacity(xml.len() / 2);
    let mut blob: Vec<u8> = Vec::new();
    let mut rest = xml;
    while let Some(at) = rest.find(OPEN) {
        head.push_str(&rest[..at]);
        let tag_end = at + rest[at..].find('>').unwrap_or(rest.len() - at - 1);
        let tag = &rest[at..tag_end];
        let body_end = tag_end + rest[tag_end..].find("</DataArray>").unwrap_or(0);
        let body = &rest[tag_end + 1..body_end];
        if !tag.contains(r#"format="ascii""#) || body_end <= tag_end {
            head.push_str(&rest[at..tag_end + 1]);
            rest = &rest[tag_end + 1..];
            continue;
        }
        let mut bytes = Vec::new();
        let int = tag.contains(r#"type="Int32""#);
        for v in body.split_whitespace() {
            if int {
                bytes.extend_from_slice(&v.parse::<i32>().unwrap_or(0).to_le_bytes());
            } else {
                bytes.extend_from_slice(&v.parse::<f64>().unwrap_or(f64::NAN).to_le_bytes());
            }
        }
        let tag = tag.replace(
            r#"format="ascii""#,
            &format!(r#"format="appended" offset="{}""#, blob.len()),
        );
        head.push_str(&tag);
        head.push_str("/>");
        blob.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
        blob.extend_from_slice(&bytes);
        rest = &rest[body_end + "</DataArray>".len()..];
    }
    let close = rest.rfind("</VTKFile>").unwrap_or(rest.len());
    head.push_str(&rest[..close]);
    let mut out = head.into_bytes();
    out.extend_from_slice(b"<AppendedData encoding=\"raw\">_");
    out.extend_from_slice(&blob);
    out.extend_from_slice(b"</AppendedData>\n");
    out.extend_from_slice(&rest.as_bytes()[close..]);
    out
}

/// The `.pvd` collection of snapshots `(time, file name relative to the collection)`.
pub fn pvd(entries: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (t, f) in entries {
        let _ = writeln!(s, r#"<DataSet timestep="{t}" part="0" file="{f}"/>"#);
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// Write one snapshot file `vtk/geometry_NNNNNN.vtp` (`index`), whole or not at all, and add
/// it to `entries`; [`write_pvd`] then lists it.
pub fn write_snapshot(
    dir: &Path,
    index: usize,
    t: f64,
    nodes: &[NodeOut],
    hub: &[Vec<Vector3<f64>>],
    binary: bool,
    entries: &mut Vec<(f64, String)>,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir.join("vtk"))?;
    let name = format!("vtk/geometry_{index:06}.vtp");
    let bytes = if binary {
        vtp_appended(t, nodes, hub)
    } else {
        vtp(t, nodes, hub).into_bytes()
    };
    super::replace_unsynced(&dir.join(&name), &bytes)?;
    entries.push((t, name));
    Ok(())
}

/// Write `geometry.pvd`, the collection of `entries`, replacing the old one whole.
pub fn write_pvd(dir: &Path, entries: &[(f64, String)]) -> std::io::Result<()> {
    super::replace_unsynced(&dir.join("geometry.pvd"), pvd(entries).as_bytes())
}
