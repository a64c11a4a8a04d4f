//! The array's track on the chart: at every output time, the tow point, the middle of the last
//! section (the array) and the tail in latitude and longitude, as CSV and GeoJSON (written for
//! a scene with an origin: a navigation log's).

use std::io::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::plan::export::Origin;
use crate::sim::{Observer, Shape};

/// One row of array_track.csv.
#[derive(Clone, Debug, Serialize)]
pub struct TrackRow {
    /// s from the start.
    pub t_s: f64,
    /// The tow point.
    pub tow_lat_deg: f64,
    /// The tow point.
    pub tow_lon_deg: f64,
    /// The middle of the last section.
    pub array_lat_deg: f64,
    /// The middle of the last section.
    pub array_lon_deg: f64,
    /// Its depth, m.
    pub array_depth_m: f64,
    /// The tail.
    pub tail_lat_deg: f64,
    /// The tail.
    pub tail_lon_deg: f64,
    /// Its depth, m.
    pub tail_depth_m: f64,
}

/// Collects the track at every output time (a simulation observer).
pub struct ArrayTrack {
    origin: Origin,
    /// The last section's middle, m from the tail.
    array_from_tail: f64,
    /// The rows so far.
    pub rows: Vec<TrackRow>,
}

impl ArrayTrack {
    /// For a cable of `section_lengths` about `origin`.
    pub fn new(origin: Origin, section_lengths: &[f64]) -> Self {
        let last = section_lengths.last().copied().unwrap_or(0.0);
        Self { origin, array_from_tail: 0.5 * last, rows: Vec::new() }
    }

    /// Writes array_track.csv and array_track.geojson into `dir`.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let mut w = csv::Writer::from_path(dir.join("array_track.csv"))?;
        for r in &self.rows {
            w.serialize(r)?;
        }
        w.flush()?;
        use geojson::{Feature, Geometry, JsonObject, Value};
        let line = |name: &str, pts: Vec<Vec<f64>>| {
            let mut p = JsonObject::new();
            p.insert("name".into(), name.into());
            Feature { geometry: Some(Geometry::new(Value::LineString(pts))), properties: Some(p), ..Default::default() }
        };
        let features = vec![
            line("tow point", self.rows.iter().map(|r| vec![r.tow_lon_deg, r.tow_lat_deg]).collect()),
            line(
                "array (middle of the last section)",
                self.rows.iter().map(|r| vec![r.array_lon_deg, r.array_lat_deg]).collect(),
            ),
            line("tail", self.rows.iter().map(|r| vec![r.tail_lon_deg, r.tail_lat_deg]).collect()),
        ];
        let mut f = std::fs::File::create(dir.join("array_track.geojson"))?;
        writeln!(
            f,
            "{}",
            geojson::GeoJson::from(geojson::FeatureCollection { bbox: None, features, foreign_members: None })
        )
    }
}

impl Observer for ArrayTrack {
    fn on_shape(&mut self, shape: &Shape) {
        let n = shape.r.len();
        if n == 0 {
            return;
        }
        // Counted from the tail: a winch changes the tow cable's length, not the array's.
        let array_s = shape.s[n - 1] - self.array_from_tail;
        let k = (shape.s.partition_point(|s| *s < array_s)).min(n - 1);
        let at = |p: [f64; 3]| self.origin.to_lat_lon(p[0], p[1]);
        let (tow, array, tail) = (at(shape.r[0]), at(shape.r[k]), at(shape.r[n - 1]));
        self.rows.push(TrackRow {
            t_s: shape.t,
            tow_lat_deg: tow.0,
            tow_lon_deg: tow.1,
            array_lat_deg: array.0,
            array_lon_deg: array.1,
            array_depth_m: 0.0 - shape.r[k][2],
            tail_lat_deg: tail.0,
            tail_lon_deg: tail.1,
            tail_depth_m: 0.0 - shape.r[n - 1][2],
        });
    }
}
