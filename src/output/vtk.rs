//! The cable's shapes for ParaView: one VTK XML unstructured grid (.vtu) per output time and a
//! .pvd collection of them with their times.
//!
//! Each shape is the cable's nodes as points and its segments as line cells (VTK type 3), which
//! together draw the cable as a polyline; meshio, which reads no poly-line cells, reads them too.
//! Point data: tension (N), depth (m), the unstretched arc length (m), the section's index and
//! the curvature (1/m) of the node polyline (the turning angle at a node over the mean length of
//! its two segments; zero at the ends). Cell data: each segment's section. ASCII, so that a
//! person can read it too.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::sim::{Observer, Shape};

/// Writes every output time's shape as `DIR/vtk/NAME_NNNN.vtu` and, at the end,
/// `DIR/NAME.pvd` (a simulation observer; the first error is kept and the rest skipped).
pub struct VtkWriter {
    dir: PathBuf,
    name: String,
    /// Where each section starts and ends along the unstretched cable, m.
    section_ends: Vec<f64>,
    written: Vec<(f64, String)>,
    error: Option<std::io::Error>,
}

impl VtkWriter {
    /// A writer into `dir` for a cable of sections of `section_lengths` (from the tow point).
    pub fn new(dir: &Path, name: &str, section_lengths: &[f64]) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir.join("vtk"))?;
        let mut ends = Vec::with_capacity(section_lengths.len());
        let mut s = 0.0;
        for l in section_lengths {
            s += l;
            ends.push(s);
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            section_ends: ends,
            written: Vec::new(),
            error: None,
        })
    }

    /// The section holding arc length `s` (the segment's midpoint for a cell) on a cable
    /// `total` long: a winch changes the first section's length only, so the others' ends are
    /// counted back from the tail.
    fn section_on(&self, s: f64, total: f64) -> usize {
        let built = self.section_ends.last().copied().unwrap_or(0.0);
        let s = s - (total - built);
        let first = self.section_ends.first().copied().unwrap_or(0.0);
        // On the first section (the tow cable, paid out or hauled in) whatever its length.
        if s <= first + 1e-9 {
            return 0;
        }
        self.section_ends.partition_point(|e| *e < s - 1e-9).min(self.section_ends.len().saturating_sub(1))
    }

    /// The section holding arc length `s` on the cable as built.
    #[cfg(test)]
    fn section(&self, s: f64) -> usize {
        self.section_on(s, self.section_ends.last().copied().unwrap_or(0.0))
    }

    /// Writes the .pvd and says how it went.
    pub fn finish(&mut self) -> std::io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let mut f = std::fs::File::create(self.dir.join(format!("{}.pvd", self.name)))?;
        writeln!(f, "<?xml version=\"1.0\"?>")?;
        writeln!(f, "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">")?;
        writeln!(f, "  <Collection>")?;
        for (t, file) in &self.written {
            writeln!(f, "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"vtk/{file}\"/>")?;
        }
        writeln!(f, "  </Collection>")?;
        writeln!(f, "</VTKFile>")
    }

    fn write_one(&mut self, shape: &Shape) -> std::io::Result<()> {
        let file = format!("{}_{:04}.vtu", self.name, self.written.len());
        std::fs::write(self.dir.join("vtk").join(&file), self.vtu(shape))?;
        self.written.push((shape.t, file));
        Ok(())
    }

    /// One shape as a .vtu document.
    pub fn vtu(&self, shape: &Shape) -> String {
        let n = shape.r.len();
        let mut s = String::new();
        let _ = writeln!(s, "<?xml version=\"1.0\"?>");
        let _ = writeln!(s, "<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">");
        let _ = writeln!(s, "  <UnstructuredGrid>");
        let _ = writeln!(s, "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{}\">", n.saturating_sub(1));
        let _ = writeln!(s, "      <PointData Scalars=\"tension_n\">");
        let curvature = curvature(&shape.r);
        let total = shape.s.last().copied().unwrap_or(0.0);
        let sections: Vec<f64> = shape.s.iter().map(|&x| self.section_on(x, total) as f64).collect();
        let depth: Vec<f64> = shape.r.iter().map(|p| 0.0 - p[2]).collect();
        for (name, values) in [
            ("tension_n", &shape.tension),
            ("depth_m", &depth),
            ("s_m", &shape.s),
            ("curvature_1_m", &curvature),
            ("section", &sections),
        ] {
            array(&mut s, name, 1, values.iter().copied());
        }
        let _ = writeln!(s, "      </PointData>");
        let _ = writeln!(s, "      <CellData Scalars=\"section\">");
        let cell_sections = shape.s.windows(2).map(|w| self.section_on(0.5 * (w[0] + w[1]), total) as f64);
        array(&mut s, "section", 1, cell_sections);
        let _ = writeln!(s, "      </CellData>");
        let _ = writeln!(s, "      <Points>");
        array(&mut s, "Points", 3, shape.r.iter().flatten().copied());
        let _ = writeln!(s, "      </Points>");
        let _ = writeln!(s, "      <Cells>");
        let ints = |s: &mut String, name: &str, it: &mut dyn Iterator<Item = usize>| {
            let _ = write!(s, "        <DataArray type=\"Int64\" Name=\"{name}\" format=\"ascii\">");
            for v in it {
                let _ = write!(s, " {v}");
            }
            let _ = writeln!(s, " </DataArray>");
        };
        ints(&mut s, "connectivity", &mut (0..n.saturating_sub(1)).flat_map(|i| [i, i + 1]));
        ints(&mut s, "offsets", &mut (1..n).map(|i| 2 * i));
        let _ = writeln!(
            s,
            "        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">{} </DataArray>",
            " 3".repeat(n.saturating_sub(1))
        );
        let _ = writeln!(s, "      </Cells>");
        let _ = writeln!(s, "    </Piece>");
        let _ = writeln!(s, "  </UnstructuredGrid>");
        let _ = writeln!(s, "</VTKFile>");
        s
    }
}

/// One Float64 data array of `components` per tuple.
fn array(s: &mut String, name: &str, components: usize, values: impl Iterator<Item = f64>) {
    // Scalars carry no component count: readers then give them as one value per point.
    let count = if components == 1 { String::new() } else { format!(" NumberOfComponents=\"{components}\"") };
    let _ = write!(s, "        <DataArray type=\"Float64\" Name=\"{name}\"{count} format=\"ascii\">");
    for v in values {
        let _ = write!(s, " {}", if v.is_finite() { v } else { 0.0 });
    }
    let _ = writeln!(s, " </DataArray>");
}

/// The node polyline's curvature: the turning angle at each interior node over the mean of its
/// two segments' lengths; zero at the ends.
pub fn curvature(r: &[[f64; 3]]) -> Vec<f64> {
    let n = r.len();
    let mut k = vec![0.0; n];
    let sub = |a: [f64; 3], b: [f64; 3]| [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    for j in 1..n.saturating_sub(1) {
        let (a, b) = (sub(r[j - 1], r[j]), sub(r[j], r[j + 1]));
        let (la, lb) = (norm(a), norm(b));
        if la > 0.0 && lb > 0.0 {
            let c = ((a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (la * lb)).clamp(-1.0, 1.0);
            k[j] = c.acos() / (0.5 * (la + lb));
        }
    }
    k
}

impl Observer for VtkWriter {
    fn on_shape(&mut self, shape: &Shape) {
        if self.error.is_none() {
            if let Err(e) = self.write_one(shape) {
                self.error = Some(e);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arc_of_radius_100_has_curvature_a_hundredth() {
        let r: Vec<[f64; 3]> = (0..20)
            .map(|i| {
                let a = i as f64 * 0.01;
                [100.0 * a.cos(), 100.0 * a.sin(), 0.0]
            })
            .collect();
        let k = curvature(&r);
        assert_eq!((k[0], k[19]), (0.0, 0.0));
        for v in &k[1..19] {
            assert!((v - 0.01).abs() < 1e-6, "{v}");
        }
    }

    #[test]
    fn the_sections_of_nodes_and_segments() {
        let w = VtkWriter::new(
            &std::env::temp_dir().join(format!("towcable-vtk-{}", std::process::id())),
            "x",
            &[1000.0, 300.0],
        )
        .unwrap();
        assert_eq!((w.section(0.0), w.section(1000.0), w.section(1000.1), w.section(1300.0)), (0, 0, 1, 1));
        // A winch paid out 100 m: the tow cable runs to 1100 m, the array keeps its 300 m.
        assert_eq!(
            (w.section_on(1050.0, 1400.0), w.section_on(1100.0, 1400.0), w.section_on(1100.1, 1400.0)),
            (0, 0, 1)
        );
        // Hauled in 100 m.
        assert_eq!((w.section_on(899.0, 1200.0), w.section_on(900.1, 1200.0), w.section_on(1200.0, 1200.0)), (0, 1, 1));
        let shape = Shape {
            t: 1.0,
            s: vec![0.0, 1000.0, 1300.0],
            r: vec![[0.0; 3], [0.0, -990.0, -140.0], [0.0, -1280.0, -200.0]],
            tension: vec![9e3, 2e3, 100.0],
        };
        let v = w.vtu(&shape);
        assert!(v.contains("NumberOfPoints=\"3\" NumberOfCells=\"2\""));
        assert!(v.contains("Name=\"connectivity\" format=\"ascii\"> 0 1 1 2 </DataArray>"));
        assert!(v.contains("Name=\"depth_m\" format=\"ascii\"> 0 140 200 </DataArray>"));
        let _ = std::fs::remove_dir_all(&w.dir);
    }
}
