//! Deserialising into fixed-capacity collections with an error that names the capacity.
//!
//! `heapless` refuses an over-long sequence with a bare "invalid length"; a person editing a
//! mission file needs to know which planner limit they hit.

use core::fmt;
use core::marker::PhantomData;

use heapless::{String, Vec};
use serde::de::{Deserializer, Error, SeqAccess, Visitor};
use serde::Deserialize;

struct BoundedVec<T, const N: usize> {
    limit: &'static str,
    item: PhantomData<T>,
}

impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for BoundedVec<T, N> {
    type Value = Vec<T, N>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a list of at most {N} entries")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = Vec::new();
        while let Some(item) = seq.next_element()? {
            out.push(item).map_err(|_| {
                A::Error::custom(format_args!(
                    "more than {N} entries: the planner's capacity {} is {N}",
                    self.limit
                ))
            })?;
        }
        Ok(out)
    }
}

/// A list of at most `N` entries; `limit` names the constant of [`crate::limits`].
pub fn vec<'de, D, T, const N: usize>(d: D, limit: &'static str) -> Result<Vec<T, N>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    d.deserialize_seq(BoundedVec::<T, N> {
        limit,
        item: PhantomData,
    })
}

struct BoundedString<const N: usize>;

impl<const N: usize> Visitor<'_> for BoundedString<N> {
    type Value = String<N>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a string of at most {N} bytes")
    }

    fn visit_str<E: Error>(self, s: &str) -> Result<Self::Value, E> {
        String::try_from(s).map_err(|_| {
            E::custom(format_args!(
                "{} bytes is too long: names are at most {N} bytes (MAX_NAME_BYTES)",
                s.len()
            ))
        })
    }
}

/// A string of at most `N` bytes.
pub fn string<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<String<N>, D::Error> {
    d.deserialize_str(BoundedString::<N>)
}
