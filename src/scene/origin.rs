//! The problem's `origin`: its start point on the earth and its time, validated.

use time::OffsetDateTime;

use super::problem::OriginSpec;
use crate::plan::export::Origin;

impl OriginSpec {
    /// The start point and time; the error names the field.
    pub fn build(&self) -> Result<Origin, (&'static str, String)> {
        let spec = self;
        if !(spec.lat_deg.is_finite() && spec.lat_deg.abs() <= 90.0) {
            return Err(("lat_deg", format!("must be within -90..90 degrees, not {}", spec.lat_deg)));
        }
        if !(spec.lon_deg.is_finite() && spec.lon_deg.abs() <= 180.0) {
            return Err(("lon_deg", format!("must be within -180..180 degrees, not {}", spec.lon_deg)));
        }
        let start = match &spec.time_utc {
            None => OffsetDateTime::UNIX_EPOCH,
            Some(t) => OffsetDateTime::parse(t, &time::format_description::well_known::Rfc3339)
                .map_err(|e| ("time_utc", format!("`{t}` is not an RFC 3339 time ({e})")))?,
        };
        Ok(Origin { lat_deg: spec.lat_deg, lon_deg: spec.lon_deg, start })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_origins_name_their_field() {
        let bad = |lat, lon, t: Option<&str>| {
            OriginSpec { lat_deg: lat, lon_deg: lon, time_utc: t.map(String::from) }.build()
        };
        assert_eq!(bad(91.0, 0.0, None).unwrap_err().0, "lat_deg");
        assert_eq!(bad(0.0, f64::NAN, None).unwrap_err().0, "lon_deg");
        assert_eq!(bad(0.0, 0.0, Some("yesterday")).unwrap_err().0, "time_utc");
        assert!(bad(0.0, 0.0, Some("2026-06-01T08:00:00Z")).is_ok());
    }
}
