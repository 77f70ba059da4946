//! Arrays of a fixed length, read exactly.
//!
//! serde reads a `[f32; 3]` by taking three elements of the TOML array, and the TOML
//! deserializer does not refuse the ones left over: `position = [1, 2, 3, 4]` would load as
//! `[1, 2, 3]`. Every fixed-length array of the scene format is read through these
//! functions (`#[serde(deserialize_with = "...")]`), which read the whole array and refuse
//! any length but the one expected, naming both.

use serde::de::{Deserialize, Deserializer, Error};
use toml::Spanned;

fn exactly<E: Error, T, const N: usize>(items: Vec<T>) -> Result<[T; N], E> {
    let found = items.len();
    items
        .try_into()
        .map_err(|_| E::invalid_length(found, &format!("an array of {N} numbers").as_str()))
}

/// `[T; N]`, exactly `N` elements.
pub fn array<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    exactly(Vec::<T>::deserialize(d)?)
}

/// `Spanned<[T; N]>`, exactly `N` elements.
pub fn spanned_array<'de, D, T, const N: usize>(d: D) -> Result<Spanned<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let items = Spanned::<Vec<T>>::deserialize(d)?;
    let span = items.span();
    Ok(Spanned::new(span, exactly(items.into_inner())?))
}

/// `Option<[T; N]>`, exactly `N` elements when present (the field needs
/// `#[serde(default)]` beside it).
pub fn option_array<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<Vec<T>>::deserialize(d)?.map(exactly).transpose()
}

/// `Vec<[T; N]>`, each element exactly `N` long.
pub fn vec_of_arrays<'de, D, T, const N: usize>(d: D) -> Result<Vec<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Vec::<Vec<T>>::deserialize(d)?
        .into_iter()
        .map(exactly)
        .collect()
}

/// `Option<Vec<[T; N]>>`, each element exactly `N` long (with `#[serde(default)]`).
pub fn option_vec_of_arrays<'de, D, T, const N: usize>(
    d: D,
) -> Result<Option<Vec<[T; N]>>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<Vec<Vec<T>>>::deserialize(d)?
        .map(|v| v.into_iter().map(exactly).collect())
        .transpose()
}
