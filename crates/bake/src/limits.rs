//! Bounds a spec is checked against before anything is expanded or solved (issue 15): arrays
//! of exactly the right length, and at most [`MAX_ENTRIES`] entries.

use serde::de::{Deserializer, Error as _, SeqAccess, Visitor};
use std::fmt;

/// The most entries one spec may define (problems plus every grid's product). Beyond it a
/// typo (`end_dx` with 1000 values for 10) would make a library of gigabytes and a bake of
/// days; the count is computed from the list lengths before any entry is built. Split a larger
/// bake into several specs.
pub const MAX_ENTRIES: u64 = 100_000;

/// The number of entries of a grid whose lists have these lengths, or `None` when it does
/// not even fit in a `u64`.
pub fn grid_size(lengths: &[usize]) -> Option<u64> {
    lengths
        .iter()
        .try_fold(1u64, |n, &l| n.checked_mul(u64::try_from(l).ok()?))
}

/// Reads an array of exactly `N` numbers, refusing one too long as well as one too short
/// (serde's own `[f64; N]` stops reading after N elements and so silently drops the rest).
fn exact<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
    key: &'static str,
    what: &'static str,
) -> Result<[f64; N], D::Error> {
    struct V<const N: usize> {
        key: &'static str,
        what: &'static str,
    }
    impl<'de, const N: usize> Visitor<'de> for V<N> {
        type Value = [f64; N];
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "`{}` as an array of {N} numbers ({})", self.key, self.what)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut out = [0.0; N];
            let mut n = 0usize;
            while let Some(v) = seq.next_element::<f64>()? {
                if n < N {
                    out[n] = v;
                }
                n += 1;
            }
            if n != N {
                return Err(A::Error::custom(format!(
                    "`{}` takes {N} numbers ({}), got {n}; give exactly {N}",
                    self.key, self.what
                )));
            }
            Ok(out)
        }
    }
    d.deserialize_seq(V::<N> { key, what })
}

/// A boundary position `[x, y, phi]`, exactly three numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position(pub [f64; 3]);

impl<'de> serde::Deserialize<'de> for Position {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        exact(d, "position", "x, y, phi").map(Position)
    }
}

/// A boundary velocity `[xd, yd, phid]`, exactly three numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Velocity(pub [f64; 3]);

impl<'de> serde::Deserialize<'de> for Velocity {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        exact(d, "velocity", "xd, yd, phid").map(Velocity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    struct S {
        position: Position,
    }

    #[test]
    fn arrays_of_the_wrong_length_are_refused_both_ways() {
        let ok: S = toml::from_str("position = [1.0, 2.0, 3.0]").unwrap();
        assert_eq!(ok.position.0, [1.0, 2.0, 3.0]);
        for (text, n) in [
            ("[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]", 6),
            ("[1.0, 2.0]", 2),
            ("[]", 0),
        ] {
            let e = toml::from_str::<S>(&format!("position = {text}")).unwrap_err();
            assert!(
                e.message()
                    .contains(&format!("`position` takes 3 numbers (x, y, phi), got {n}")),
                "{e}"
            );
        }
    }

    #[test]
    fn grid_sizes_are_counted_without_overflow() {
        assert_eq!(grid_size(&[]), Some(1));
        assert_eq!(grid_size(&[2, 3, 5]), Some(30));
        assert_eq!(grid_size(&[1 << 40, 1 << 40]), None);
    }
}
