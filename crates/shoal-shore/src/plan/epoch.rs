//! The mission's common start epoch: relative (`start_lead_s`: the fleet time at which the
//! shore plans, plus a lead) or absolute (`start_utc`, a TOML offset date-time such as
//! `2025-07-01T09:30:00Z`, turned into Unix seconds — the fleet time of `shoal shore --clock
//! wall` and of real-time agents).

use toml::value::{Datetime, Offset};

/// When the paths start.
#[derive(Debug, Clone, PartialEq)]
pub enum StartEpoch {
    /// The fleet time of planning plus `lead_s`.
    Lead { lead_s: f64 },
    /// An absolute time: Unix seconds (UTC), and the date-time as written.
    Utc { unix_s: f64, text: String },
}

impl StartEpoch {
    /// The common start epoch for a plan made at fleet time `planned_at_s`.
    pub fn epoch_s(&self, planned_at_s: f64) -> f64 {
        match self {
            StartEpoch::Lead { lead_s } => planned_at_s + lead_s,
            StartEpoch::Utc { unix_s, .. } => *unix_s,
        }
    }
}

/// Days from 1970-01-01 to the proleptic Gregorian date (H. Hinnant's `days_from_civil`).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = if y >= 0 { y } else { y - 399 } / 400;
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Unix seconds of an offset date-time (a local date-time, a date or a time alone is refused:
/// an epoch needs its offset from UTC). A leap second (:60) counts as the next second's start,
/// as Unix time has none.
pub fn unix_seconds(dt: &Datetime) -> Result<f64, String> {
    let (Some(date), Some(time), Some(offset)) = (dt.date, dt.time, dt.offset) else {
        return Err(format!(
            "`{dt}` needs a date, a time and an offset from UTC, e.g. 2025-07-01T09:30:00Z"
        ));
    };
    let days = days_from_civil(
        i64::from(date.year),
        i64::from(date.month),
        i64::from(date.day),
    );
    let offset_min = match offset {
        Offset::Z => 0,
        Offset::Custom { minutes } => i64::from(minutes),
    };
    let secs = days * 86_400
        + i64::from(time.hour) * 3600
        + i64::from(time.minute) * 60
        + i64::from(time.second.unwrap_or(0))
        - offset_min * 60;
    Ok(secs as f64 + f64::from(time.nanosecond.unwrap_or(0)) * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(text: &str) -> Result<f64, String> {
        unix_seconds(&text.parse::<Datetime>().unwrap())
    }

    #[test]
    fn offset_date_times_are_unix_seconds() {
        assert_eq!(at("1970-01-01T00:00:00Z"), Ok(0.0));
        // `date -u -d 2025-07-01T09:30:00Z +%s`
        assert_eq!(at("2025-07-01T09:30:00Z"), Ok(1_751_362_200.0));
        assert_eq!(at("2025-07-01T11:30:00+02:00"), Ok(1_751_362_200.0));
        assert_eq!(at("2000-02-29T12:00:00.5Z"), Ok(951_825_600.5));
        assert_eq!(at("1969-12-31T23:59:59Z"), Ok(-1.0));
        assert!(
            at("2025-07-01T09:30:00")
                .unwrap_err()
                .contains("offset from UTC")
        );
        assert!(at("2025-07-01").is_err());
        let e = StartEpoch::Lead { lead_s: 3.0 };
        assert_eq!(e.epoch_s(10.0), 13.0);
    }
}
