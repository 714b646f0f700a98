//! How sequences hold observations: vector groups as `f32`, image groups as bytes.
//!
//! A 64 × 64 RGB image is 12 288 values; as `f32` in replay that is 48 KiB per observation, as
//! bytes 12 KiB. Every image value is an integer 0–255 (the camera's contract), so the bytes are
//! exact: [`ObsPacking::split`] then [`ObsPacking::join`] gives the observation back bit for bit.
//! Without image groups the packing is the identity — no bytes, the `f32` part is the whole
//! observation — so runs without a camera store, checkpoint and batch exactly as before.

use infoasym_spec::ObservationSpec;

/// Which ranges of a full observation are images.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObsPacking {
    obs_dim: usize,
    /// `(offset, len)` of each image group, ascending.
    images: Vec<(usize, usize)>,
}

impl ObsPacking {
    /// The packing of `spec`'s observations.
    pub fn of(spec: &ObservationSpec) -> Self {
        ObsPacking { obs_dim: spec.dim(), images: spec.images().into_iter().map(|(o, s)| (o, s.len())).collect() }
    }

    /// Observations of `obs_dim` vector values, no images.
    pub fn plain(obs_dim: usize) -> Self {
        ObsPacking { obs_dim, images: Vec::new() }
    }

    /// Full observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Image values per observation (stored as bytes).
    pub fn pixel_dim(&self) -> usize {
        self.images.iter().map(|r| r.1).sum()
    }

    /// Vector values per observation (stored as `f32`).
    pub fn vector_dim(&self) -> usize {
        self.obs_dim - self.pixel_dim()
    }

    /// True when there is no image group.
    pub fn is_plain(&self) -> bool {
        self.images.is_empty()
    }

    /// Bytes one stored observation takes in replay.
    pub fn bytes_per_observation(&self) -> usize {
        4 * self.vector_dim() + self.pixel_dim()
    }

    /// Writes `obs`'s vector values into `floats` and its image values into `bytes` (each
    /// `vector_dim` / `pixel_dim` long).
    pub fn split(&self, obs: &[f32], floats: &mut [f32], bytes: &mut [u8]) {
        let (mut at, mut f, mut b) = (0, 0, 0);
        for &(off, len) in &self.images {
            floats[f..f + off - at].copy_from_slice(&obs[at..off]);
            f += off - at;
            for (dst, &v) in bytes[b..b + len].iter_mut().zip(&obs[off..off + len]) {
                *dst = v.clamp(0.0, 255.0) as u8;
            }
            b += len;
            at = off + len;
        }
        floats[f..].copy_from_slice(&obs[at..]);
    }

    /// Rebuilds the full observation from its stored parts into `out` (cleared first).
    pub fn join(&self, floats: &[f32], bytes: &[u8], out: &mut Vec<f32>) {
        out.clear();
        let (mut at, mut f, mut b) = (0, 0, 0);
        for &(off, len) in &self.images {
            out.extend_from_slice(&floats[f..f + off - at]);
            f += off - at;
            out.extend(bytes[b..b + len].iter().map(|&v| f32::from(v)));
            b += len;
            at = off + len;
        }
        out.extend_from_slice(&floats[f..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use infoasym_spec::{ImageShape, ObsGroup};

    #[test]
    fn images_round_trip_through_bytes_and_plain_observations_are_untouched() {
        let spec = ObservationSpec::from_groups(vec![
            (ObsGroup::Proprio, vec![("joints".into(), 2)]),
            (ObsGroup::Global, vec![("position".into(), 1)]),
            (ObsGroup::EgocentricCamera, vec![("pixels".into(), 12)]),
        ])
        .with_image(ObsGroup::EgocentricCamera, ImageShape { height: 2, width: 2, channels: 3 });
        let packing = ObsPacking::of(&spec);
        assert_eq!((packing.vector_dim(), packing.pixel_dim(), packing.bytes_per_observation()), (3, 12, 24));
        let obs: Vec<f32> = [0.5, -1.25, 7.0].into_iter().chain((0..12).map(|i| (i * 21) as f32)).collect();
        let (mut floats, mut bytes) = (vec![0.0; 3], vec![0u8; 12]);
        packing.split(&obs, &mut floats, &mut bytes);
        assert_eq!(floats, vec![0.5, -1.25, 7.0]);
        let mut back = Vec::new();
        packing.join(&floats, &bytes, &mut back);
        assert_eq!(back, obs);
        let plain = ObsPacking::plain(3);
        let mut f = vec![0.0; 3];
        plain.split(&obs[..3], &mut f, &mut []);
        plain.join(&f, &[], &mut back);
        assert_eq!(back, obs[..3]);
    }
}
