//! FNV-1a, the hash behind spec hashes and state hashes, and the state hash of an episode.

use super::episode::{Episode, Plant};

/// FNV-1a, 64 bit: small, stable across platforms and Rust versions (unlike `DefaultHasher`).
pub struct Fnv1a(pub u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    pub fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// Serialises a 64-bit hash as 16 hex digits.
pub(crate) fn hex<S: serde::Serializer>(h: &u64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&format!("{h:016x}"))
}

/// FNV-1a over the bits of the step count, the camera pose, the joint state and s, then of the
/// images and commands still in flight (none without latency): equal hashes mean the same
/// episode state, across runs, processes and transports.
pub(super) fn state_hash(ep: &Episode) -> u64 {
    let mut h = Fnv1a::default();
    h.write(&(ep.k as u64).to_le_bytes());
    let m = ep.plant.camera_pose().to_homogeneous();
    let joints: &[&[f64]] = match &ep.plant {
        Plant::Free(_) => &[],
        Plant::Arm(a) => &[a.q(), a.q_dot()],
    };
    let in_flight = ep.pending_images.iter().flat_map(|o| &o.s);
    let commands = ep.pending_commands.iter().flatten();
    for x in m
        .iter()
        .chain(joints.iter().flat_map(|j| j.iter()))
        .chain(&ep.last.s)
        .chain(in_flight)
        .chain(commands)
    {
        h.write(&x.to_bits().to_le_bytes());
    }
    h.0
}
