//! A strict loader for hostile safetensors files.
//!
//! safetensors prevents code execution but leaves these checks to the loader (its README and
//! `attacks/` notes; other loaders shipped each of these bugs): the header is ≤ 100 MB and lies
//! inside the file; no duplicate keys; only allowed dtypes (f32); byte length = prod(shape) × 4;
//! offsets in bounds, non-overlapping and tiling the data exactly; tensor names and shapes exactly
//! those the architecture needs; no NaN or ±Inf values.

use crate::ZooError;
use serde::de::{Deserializer, MapAccess, Visitor};
use std::collections::BTreeMap;

/// Largest accepted header, bytes.
pub const MAX_HEADER: u64 = 100 * 1024 * 1024;

/// A validated tensor: shape and row-major values.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    /// Shape.
    pub shape: Vec<usize>,
    /// Values.
    pub data: Vec<f32>,
}

/// A JSON object that keeps its entries in order and refuses duplicate keys.
struct StrictObject(Vec<(String, serde_json::Value)>);

impl<'de> serde::Deserialize<'de> for StrictObject {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = StrictObject;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<StrictObject, A::Error> {
                let mut out: Vec<(String, serde_json::Value)> = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, serde_json::Value>()? {
                    if out.iter().any(|(e, _)| *e == k) {
                        return Err(serde::de::Error::custom(format!("duplicate key `{k}`")));
                    }
                    out.push((k, v));
                }
                Ok(StrictObject(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// Parses and checks `bytes` against the expected `(name, shape)` list.
pub fn load(bytes: &[u8], expected: &[(String, Vec<usize>)], file: &str) -> Result<BTreeMap<String, Tensor>, ZooError> {
    let bad = |why: String| ZooError::BadWeights { file: file.into(), why };
    if bytes.len() < 8 {
        return Err(bad(format!("truncated: {} bytes, not even a header length", bytes.len())));
    }
    let n = u64::from_le_bytes(bytes[..8].try_into().map_err(|_| bad("truncated".into()))?);
    if n > MAX_HEADER {
        return Err(bad(format!("header length {n} exceeds the 100 MB limit")));
    }
    let end = 8u64.checked_add(n).ok_or_else(|| bad("header length overflows".into()))?;
    if end > bytes.len() as u64 {
        return Err(bad(format!("header length {n} runs past the end of the {}-byte file", bytes.len())));
    }
    let header = &bytes[8..end as usize];
    let data = &bytes[end as usize..];
    let obj: StrictObject =
        serde_json::from_slice(header).map_err(|e| bad(format!("header is not a valid JSON object: {e}")))?;
    let mut entries: Vec<(String, Vec<usize>, usize, usize)> = Vec::new();
    for (name, v) in obj.0 {
        if name == "__metadata__" {
            if !v.as_object().is_some_and(|m| m.values().all(|x| x.is_string())) {
                return Err(bad("__metadata__ must map strings to strings".into()));
            }
            continue;
        }
        let dtype =
            v.get("dtype").and_then(|d| d.as_str()).ok_or_else(|| bad(format!("tensor `{name}` has no dtype")))?;
        if dtype != "F32" {
            return Err(bad(format!("tensor `{name}` has dtype {dtype}; only F32 is allowed")));
        }
        let shape: Vec<usize> = v
            .get("shape")
            .and_then(|s| s.as_array())
            .ok_or_else(|| bad(format!("tensor `{name}` has no shape")))?
            .iter()
            .map(|x| x.as_u64().map(|u| u as usize))
            .collect::<Option<_>>()
            .ok_or_else(|| bad(format!("tensor `{name}` has a non-integer dimension")))?;
        let offs = v.get("data_offsets").and_then(|s| s.as_array()).filter(|a| a.len() == 2);
        let (b, e) = match offs.map(|a| (a[0].as_u64(), a[1].as_u64())) {
            Some((Some(b), Some(e))) => (b as usize, e as usize),
            _ => return Err(bad(format!("tensor `{name}` needs data_offsets [begin, end]"))),
        };
        if b > e || e > data.len() {
            return Err(bad(format!(
                "tensor `{name}` offsets [{b}, {e}] are outside the {}-byte data section",
                data.len()
            )));
        }
        let count = shape
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d))
            .ok_or_else(|| bad(format!("tensor `{name}` shape overflows")))?;
        if count.checked_mul(4) != Some(e - b) {
            return Err(bad(format!(
                "tensor `{name}` has {} bytes but shape {shape:?} needs {}",
                e - b,
                count.saturating_mul(4)
            )));
        }
        entries.push((name, shape, b, e));
    }
    let mut spans: Vec<(usize, usize, &str)> = entries.iter().map(|(n, _, b, e)| (*b, *e, n.as_str())).collect();
    spans.sort();
    let mut cursor = 0;
    for (b, e, name) in &spans {
        if *b < cursor {
            return Err(bad(format!("tensor `{name}` overlaps the previous tensor's bytes")));
        }
        if *b > cursor {
            return Err(bad(format!("gap of {} bytes before tensor `{name}`: offsets must tile the data", b - cursor)));
        }
        cursor = *e;
    }
    if cursor != data.len() {
        return Err(bad(format!("{} trailing bytes after the last tensor", data.len() - cursor)));
    }
    let want: BTreeMap<&str, &Vec<usize>> = expected.iter().map(|(n, s)| (n.as_str(), s)).collect();
    let have: BTreeMap<&str, &Vec<usize>> = entries.iter().map(|(n, s, _, _)| (n.as_str(), s)).collect();
    let missing: Vec<&&str> = want.keys().filter(|k| !have.contains_key(*k)).collect();
    let extra: Vec<&&str> = have.keys().filter(|k| !want.contains_key(*k)).collect();
    if !missing.is_empty() || !extra.is_empty() {
        return Err(bad(format!(
            "tensor names differ from the architecture: missing {missing:?}, unexpected {extra:?}"
        )));
    }
    for (n, s) in &want {
        if have[n] != *s {
            return Err(bad(format!("tensor `{n}` has shape {:?}; the architecture needs {s:?}", have[n])));
        }
    }
    let mut out = BTreeMap::new();
    for (name, shape, b, e) in entries {
        let values: Vec<f32> =
            data[b..e].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "tensor `{name}` holds {} at index {i}: non-finite weights are refused",
                values[i]
            )));
        }
        out.insert(name, Tensor { shape, data: values });
    }
    Ok(out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Builds a safetensors file from `(name, dtype, shape, offsets)` and raw data.
    pub fn file(header: &str, data: &[u8]) -> Vec<u8> {
        let mut out = (header.len() as u64).to_le_bytes().to_vec();
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(data);
        out
    }

    fn f32s(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    fn expected() -> Vec<(String, Vec<usize>)> {
        vec![("a".into(), vec![2]), ("b".into(), vec![1])]
    }

    fn good_header() -> &'static str {
        r#"{"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[1],"data_offsets":[8,12]}}"#
    }

    #[test]
    fn accepts_a_good_file() {
        let t = load(&file(good_header(), &f32s(&[1.0, 2.0, 3.0])), &expected(), "w").unwrap();
        assert_eq!(t["a"].data, vec![1.0, 2.0]);
    }

    #[test]
    fn refuses_every_hostile_variant() {
        let data = f32s(&[1.0, 2.0, 3.0]);
        let cases: Vec<(&str, Vec<u8>, &str)> = vec![
            ("truncated", vec![1, 2, 3], "truncated"),
            (
                "header past end",
                {
                    let mut f = file(good_header(), &data);
                    f[..8].copy_from_slice(&10_000u64.to_le_bytes());
                    f
                },
                "past the end",
            ),
            (
                "oversized header",
                {
                    let mut f = file(good_header(), &data);
                    f[..8].copy_from_slice(&(MAX_HEADER + 1).to_le_bytes());
                    f
                },
                "100 MB",
            ),
            (
                "dtype",
                file(&good_header().replace("\"F32\",\"shape\":[1]", "\"F64\",\"shape\":[1]"), &data),
                "only F32",
            ),
            ("shape vs bytes", file(&good_header().replace("[2],", "[3],"), &data), "needs"),
            (
                "missing tensor",
                file(r#"{"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}}"#, &data[..8]),
                "missing",
            ),
            (
                "extra tensor",
                file(
                    &good_header().replace("}}", r#"},"c":{"dtype":"F32","shape":[0],"data_offsets":[12,12]}}"#),
                    &data,
                ),
                "unexpected",
            ),
            (
                "duplicate key",
                file(
                    r#"{"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"a":{"dtype":"F32","shape":[1],"data_offsets":[8,12]}}"#,
                    &data,
                ),
                "duplicate",
            ),
            (
                "overlap",
                file(
                    r#"{"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}}"#,
                    &data[..8],
                ),
                "overlaps",
            ),
            (
                "gap",
                file(
                    r#"{"a":{"dtype":"F32","shape":[2],"data_offsets":[4,12]},"b":{"dtype":"F32","shape":[1],"data_offsets":[12,16]}}"#,
                    &f32s(&[0.0; 4]),
                ),
                "gap",
            ),
            (
                "out of bounds",
                file(
                    r#"{"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[1],"data_offsets":[8,12]}}"#,
                    &data[..8],
                ),
                "outside",
            ),
            ("nan", file(good_header(), &f32s(&[1.0, f32::NAN, 3.0])), "non-finite"),
            ("inf", file(good_header(), &f32s(&[1.0, 2.0, f32::INFINITY])), "non-finite"),
            ("not json", file("{nope", &data), "JSON"),
        ];
        for (what, bytes, needle) in cases {
            let err = load(&bytes, &expected(), "w").unwrap_err().to_string();
            assert!(err.contains(needle), "{what}: {err}");
        }
    }
}
