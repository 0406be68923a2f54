//! The seed sets of an env id. The public suite is fixed and documented, so anyone can train on it
//! and rerun it; the hidden suite is drawn from a server secret, so that a score on it cannot have
//! been tuned to its seeds.

use crate::task::Fnv1a;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};

/// Episodes in a full suite.
pub const SUITE_EPISODES: usize = 100;

/// Public seed i is `PUBLIC_SEED_BASE + i`, for every env id: far from the small seeds examples
/// and training scripts use.
pub const PUBLIC_SEED_BASE: u64 = 1_000_000;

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
}

impl Suite {
    /// The first `episodes` public seeds.
    pub fn public(env_id: &str, episodes: usize) -> Self {
        Self {
            env_id: env_id.into(),
            kind: SuiteKind::Public,
            seeds: (0..episodes as u64).map(|i| PUBLIC_SEED_BASE + i).collect(),
        }
    }

    /// The first `episodes` hidden seeds: ChaCha20 keyed by the secret, one stream per env id (a
    /// keyed PRF: without the secret the seeds cannot be predicted, with it they are fixed).
    pub fn hidden(env_id: &str, secret: &[u8; 32], episodes: usize) -> Self {
        let mut rng = ChaCha20Rng::from_seed(*secret);
        let mut h = Fnv1a::default();
        h.write(env_id.as_bytes());
        rng.set_stream(h.0);
        Self {
            env_id: env_id.into(),
            kind: SuiteKind::Hidden,
            seeds: (0..episodes).map(|_| rng.next_u64()).collect(),
        }
    }

    /// The suite of `kind`; the hidden one needs the secret.
    pub fn of(env_id: &str, kind: SuiteKind, secret: &[u8; 32], episodes: usize) -> Self {
        match kind {
            SuiteKind::Public => Self::public(env_id, episodes),
            SuiteKind::Hidden => Self::hidden(env_id, secret, episodes),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn public_seeds_are_fixed_and_hidden_ones_depend_on_the_secret_and_the_env() {
        let p = Suite::public("Sphere-Arm-v1", 3);
        assert_eq!(p.seeds, vec![1_000_000, 1_000_001, 1_000_002]);
        let a = Suite::hidden("Sphere-Arm-v1", &[1; 32], 100);
        assert_eq!(a, Suite::hidden("Sphere-Arm-v1", &[1; 32], 100));
        let b = Suite::hidden("Sphere-Arm-v1", &[2; 32], 100);
        let c = Suite::hidden("Sphere-FreeCamera-v1", &[1; 32], 100);
        assert!(a.seeds.iter().zip(&b.seeds).all(|(x, y)| x != y));
        assert!(a.seeds.iter().zip(&c.seeds).all(|(x, y)| x != y));
        // A shorter suite is a prefix of the full one.
        assert_eq!(Suite::hidden("Sphere-Arm-v1", &[1; 32], 10).seeds, a.seeds[..10]);
    }
}
