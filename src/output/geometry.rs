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
    let mut s = String::new();
    let tethers = nodes.iter().map(|n| n.tether).max().unwrap_or(0);
    let _ = writeln!(s, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(
        s,
        r#"<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">"#
    );
    let _ = writeln!(s, "<PolyData>");
    let _ = writeln!(
        s,
        r#"<FieldData><DataArray type="Float64" Name="TIME" NumberOfTuples="1" format="ascii">{t}</DataArray></FieldData>"#
    );
    // The remote units: the last node of each tether.
    let tips: Vec<usize> = (0..nodes.len())
        .filter(|&i| nodes.get(i + 1).is_none_or(|m| m.tether != nodes[i].tether))
        .collect();
    let _ = writeln!(
        s,
        r#"<Piece NumberOfPoints="{}" NumberOfVerts="{}" NumberOfLines="{tethers}">"#,
        nodes.len(),
        tips.len()
    );
    let _ = writeln!(s, r#"<PointData Scalars="tension_n">"#);
    let _ = write!(
        s,
        r#"<DataArray type="Float64" Name="tension_n" format="ascii">"#
    );
    for n in nodes {
        let _ = write!(s, " {:e}", n.tension);
    }
    let _ = writeln!(s, "</DataArray>");
    let _ = write!(
        s,
        r#"<DataArray type="Float64" Name="material_coordinate_m" format="ascii">"#
    );
    for n in nodes {
        let _ = write!(s, " {}", n.p);
    }
    let _ = writeln!(s, "</DataArray>");
    let _ = write!(
        s,
        r#"<DataArray type="Int32" Name="tether" format="ascii">"#
    );
    for n in nodes {
        let _ = write!(s, " {}", n.tether);
    }
    let _ = writeln!(s, "</DataArray>\n</PointData>");
    let _ = write!(
        s,
        r#"<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">"#
    );
    for n in nodes {
        let _ = write!(s, " {:e} {:e} {:e}", n.x.x, n.x.y, n.x.z);
    }
    let _ = writeln!(s, "</DataArray></Points>");
    let _ = write!(
        s,
        r#"<Verts><DataArray type="Int32" Name="connectivity" format="ascii">"#
    );
    for i in &tips {
        let _ = write!(s, " {i}");
    }
    let _ = write!(
        s,
        r#"</DataArray><DataArray type="Int32" Name="offsets" format="ascii">"#
    );
    for k in 1..=tips.len() {
        let _ = write!(s, " {k}");
    }
    let _ = writeln!(s, "</DataArray></Verts>");
    let _ = write!(
        s,
        r#"<Lines><DataArray type="Int32" Name="connectivity" format="ascii">"#
    );
    for i in 0..nodes.len() {
        let _ = write!(s, " {i}");
    }
    let _ = writeln!(s, "</DataArray>");
    let _ = write!(
        s,
        r#"<DataArray type="Int32" Name="offsets" format="ascii">"#
    );
    for (i, n) in nodes.iter().enumerate() {
        if nodes.get(i + 1).is_none_or(|m| m.tether != n.tether) {
            let _ = write!(s, " {}", i + 1);
        }
    }
    let _ = writeln!(s, "</DataArray></Lines>\n</Piece>");
    hub_piece(&mut s, hub);
    let _ = writeln!(s, "</PolyData>\n</VTKFile>");
    s
}

/// The hub outline as a second piece of polylines.
fn hub_piece(s: &mut String, lines: &[Vec<Vector3<f64>>]) {
    let n: usize = lines.iter().map(Vec::len).sum();
    let _ = writeln!(
        s,
        r#"<Piece NumberOfPoints="{n}" NumberOfLines="{}">"#,
        lines.len()
    );
    let _ = writeln!(s, r#"<PointData Scalars="tension_n">"#);
    for (ty, name, zero) in [
        ("Float64", "tension_n", "0e0"),
        ("Float64", "material_coordinate_m", "0"),
        ("Int32", "tether", "0"),
    ] {
        let _ = write!(s, r#"<DataArray type="{ty}" Name="{name}" format="ascii">"#);
        for _ in 0..n {
            let _ = write!(s, " {zero}");
        }
        let _ = writeln!(s, "</DataArray>");
    }
    let _ = writeln!(s, "</PointData>");
    let _ = write!(
        s,
        r#"<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">"#
    );
    for p in lines.iter().flatten() {
        let _ = write!(s, " {:e} {:e} {:e}", p.x, p.y, p.z);
    }
    let _ = writeln!(s, "</DataArray></Points>");
    let _ = write!(
        s,
        r#"<Lines><DataArray type="Int32" Name="connectivity" format="ascii">"#
    );
    for i in 0..n {
        let _ = write!(s, " {i}");
    }
    let _ = write!(
        s,
        r#"</DataArray><DataArray type="Int32" Name="offsets" format="ascii">"#
    );
    let mut end = 0;
    for l in lines {
        end += l.len();
        let _ = write!(s, " {end}");
    }
    let _ = writeln!(s, "</DataArray></Lines>\n</Piece>");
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

/// Write one snapshot file and the updated collection (atomically).
pub fn write_vtk(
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
    super::atomic_write(&dir.join(&name), &{
        let xml = vtp(t, nodes, hub);
        if binary {
            appended(&xml)
        } else {
            xml.into_bytes()
        }
    })?;
    entries.push((t, name));
    super::atomic_write(&dir.join("geometry.pvd"), pvd(entries).as_bytes())
}
