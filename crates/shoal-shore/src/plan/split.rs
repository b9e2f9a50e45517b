//! A survey area split among N vehicles: the rectangle's lanes ([`super::survey::Lawnmower`])
//! are dealt out in N contiguous blocks whose sizes differ by at most one, in the order the
//! vehicles are listed; each vehicle mows its block as its own lawnmower, starting on the
//! block's first lane. With equal blocks every vehicle's route is the same route translated
//! across the lanes, so neighbours stay a block's width apart.

use std::ops::Range;

use super::survey::Lanes;
use crate::mission::Problem;

/// Lane index ranges for `n` vehicles over `lanes`.
pub fn split(lanes: &Lanes, n: usize) -> Result<Vec<Range<usize>>, Problem> {
    let total = lanes.cross_m.len();
    if n == 0 {
        return Err(Problem::new("vehicles", "lists no vehicle"));
    }
    if n > total {
        return Err(Problem::new(
            "vehicles",
            format!(
                "{n} vehicles for {total} lane(s) of {:.3} m: each vehicle needs a lane (a smaller lawnmower.spacing_m gives more)",
                lanes.spacing_m
            ),
        ));
    }
    Ok((0..n).map(|k| k * total / n..(k + 1) * total / n).collect())
}

/// A vehicle's share of the lanes.
pub fn share(lanes: &Lanes, range: Range<usize>) -> Lanes {
    Lanes {
        cross_m: lanes.cross_m[range].to_vec(),
        spacing_m: lanes.spacing_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_are_dealt_in_contiguous_balanced_blocks() {
        let lanes = Lanes {
            cross_m: (0..10).map(f64::from).collect(),
            spacing_m: 1.0,
        };
        let parts = split(&lanes, 4).unwrap();
        assert_eq!(parts, [0..2, 2..5, 5..7, 7..10]);
        let sizes: Vec<usize> = parts.iter().map(|r| r.len()).collect();
        assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1);
        assert_eq!(share(&lanes, parts[1].clone()).cross_m, [2.0, 3.0, 4.0]);
        assert!(
            split(&lanes, 11)
                .unwrap_err()
                .message
                .contains("11 vehicles for 10 lane(s)")
        );
    }
}
