//! The seed sets of an env id. The public suite is fixed and documented, so anyone can train on it
//! and rerun it; a hidden suite is drawn afresh for every evaluation from a server secret and a
//! random nonce, so that a score on it cannot have been tuned to its seeds, and reading one
//! evaluation's starts tells nothing about the next one's.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Episodes in a full suite.
pub const SUITE_EPISODES: usize = 100;

/// Public seed i is `PUBLIC_SEED_BASE + i`, for every env id: far from the small seeds examples
/// and training scripts use.
pub const PUBLIC_SEED_BASE: u64 = 1_000_000;

/// What makes one hidden draw differ from every other: 128 random bits per evaluation.
pub type Nonce = [u8; 16];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum SuiteKind {
    Public,
    Hidden,
}

impl SuiteKind {
    pub fn as_str(self) -> &'static str {
        match self {
            SuiteKind::Public => "public",
            SuiteKind::Hidden => "hidden",
        }
    }
}

/// The seeds of one suite of one env id, in the order they are run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Suite {
    pub env_id: String,
    pub kind: SuiteKind,
    pub seeds: Vec<u64>,
    /// The hidden draw's nonce (None on the public suite).
    pub nonce: Option<Nonce>,
}

impl Suite {
    /// The first `episodes` public seeds.
    pub fn public(env_id: &str, episodes: usize) -> Self {
        Self {
            env_id: env_id.into(),
            kind: SuiteKind::Public,
            seeds: (0..episodes as u64).map(|i| PUBLIC_SEED_BASE + i).collect(),
            nonce: None,
        }
    }

    /// `episodes` hidden seeds: ChaCha20 keyed by SHA-256(domain ‖ secret ‖ env id ‖ nonce), a
    /// keyed PRF: without the secret the seeds cannot be predicted, with the same secret and
    /// nonce they are the same, and every nonce gives an unrelated set.
    pub fn hidden(env_id: &str, secret: &[u8; 32], nonce: &Nonce, episodes: usize) -> Self {
        let mut key = Sha256::new();
        key.update(b"servoarena hidden suite v2\0");
        key.update(secret);
        key.update((env_id.len() as u64).to_le_bytes());
        key.update(env_id.as_bytes());
        key.update(nonce);
        let mut rng = ChaCha20Rng::from_seed(key.finalize().into());
        Self {
            env_id: env_id.into(),
            kind: SuiteKind::Hidden,
            seeds: (0..episodes).map(|_| rng.next_u64()).collect(),
            nonce: Some(*nonce),
        }
    }

    /// The suite of `kind`; a hidden one is a fresh draw (a new nonce from the OS's RNG).
    pub fn of(env_id: &str, kind: SuiteKind, secret: &[u8; 32], episodes: usize) -> Self {
        match kind {
            SuiteKind::Public => Self::public(env_id, episodes),
            SuiteKind::Hidden => Self::hidden(env_id, secret, &rand::random(), episodes),
        }
    }

    /// What a stored hidden run keeps of its seeds: SHA-256(nonce ‖ seeds as u64 little-endian),
    /// which binds the run to its draw without revealing it (None on the public suite, whose
    /// seeds are public).
    pub fn commitment(&self) -> Option<[u8; 32]> {
        let nonce = self.nonce?;
        let mut h = Sha256::new();
        h.update(nonce);
        for s in &self.seeds {
            h.update(s.to_le_bytes());
        }
        Some(h.finalize().into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn public_seeds_are_fixed_and_hidden_ones_depend_on_the_secret_the_env_and_the_nonce() {
        let p = Suite::public("Sphere-Arm-v1", 3);
        assert_eq!(p.seeds, vec![1_000_000, 1_000_001, 1_000_002]);
        assert_eq!((p.nonce, p.commitment()), (None, None));
        let a = Suite::hidden("Sphere-Arm-v1", &[1; 32], &[9; 16], 100);
        // Reproducible from the same secret and nonce.
        assert_eq!(a, Suite::hidden("Sphere-Arm-v1", &[1; 32], &[9; 16], 100));
        assert_eq!(
            a.commitment(),
            Suite::hidden("Sphere-Arm-v1", &[1; 32], &[9; 16], 100).commitment()
        );
        let b = Suite::hidden("Sphere-Arm-v1", &[2; 32], &[9; 16], 100);
        let c = Suite::hidden("Sphere-FreeCamera-v1", &[1; 32], &[9; 16], 100);
        let d = Suite::hidden("Sphere-Arm-v1", &[1; 32], &[8; 16], 100);
        for other in [&b, &c, &d] {
            assert!(a.seeds.iter().zip(&other.seeds).all(|(x, y)| x != y));
            assert_ne!(a.commitment(), other.commitment());
        }
        // A shorter draw is a prefix of the full one.
        assert_eq!(
            Suite::hidden("Sphere-Arm-v1", &[1; 32], &[9; 16], 10).seeds,
            a.seeds[..10]
        );
    }

    #[test]
    fn finding_1_every_hidden_draw_is_fresh() {
        // Before, every hidden evaluation of an id ran the same 100 starts: one read them all out.
        let a = Suite::of("ThreePoints-Arm-v1", SuiteKind::Hidden, &[3; 32], 100);
        let b = Suite::of("ThreePoints-Arm-v1", SuiteKind::Hidden, &[3; 32], 100);
        assert_ne!(a.nonce, b.nonce);
        assert!(a.seeds.iter().all(|s| !b.seeds.contains(s)), "no start in common");
        assert_eq!(
            Suite::of("ThreePoints-Arm-v1", SuiteKind::Public, &[3; 32], 5),
            Suite::public("ThreePoints-Arm-v1", 5)
        );
    }

    #[test]
    fn a_commitment_binds_the_nonce_and_every_seed() {
        let a = Suite::hidden("Sphere-Arm-v1", &[1; 32], &[9; 16], 3);
        let mut h = Sha256::new();
        h.update([9u8; 16]);
        for s in &a.seeds {
            h.update(s.to_le_bytes());
        }
        assert_eq!(a.commitment(), Some(h.finalize().into()));
        let mut b = a.clone();
        b.seeds[2] ^= 1;
        assert_ne!(a.commitment(), b.commitment());
    }
}
