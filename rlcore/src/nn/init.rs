//! Weight initialisation: Xavier (Glorot) normal, as the report uses, and
//! Kaiming (He) normal for ReLU networks as an option. Biases start at zero.

use crate::rng::{Rng, standard_normal};
use serde::{Deserialize, Serialize};

/// How weights are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Init {
    /// `N(0, 2 / (fan_in + fan_out))` (Glorot & Bengio, 2010; `torch.nn.init.xavier_normal_`).
    #[default]
    XavierNormal,
    /// `N(0, 2 / fan_in)` (He et al., 2015; `kaiming_normal_` with ReLU gain, fan-in mode).
    KaimingNormal,
}

impl Init {
    /// Standard deviation of a weight of a layer with these fans.
    pub fn std(self, fan_in: usize, fan_out: usize) -> f64 {
        match self {
            Init::XavierNormal => (2.0 / (fan_in + fan_out) as f64).sqrt(),
            Init::KaimingNormal => (2.0 / fan_in as f64).sqrt(),
        }
    }

    /// Fill `w` with draws for a layer with these fans.
    pub(crate) fn fill(self, w: &mut [f32], fan_in: usize, fan_out: usize, rng: &mut Rng) {
        let std = self.std(fan_in, fan_out);
        for v in w {
            *v = (std * standard_normal(rng)) as f32;
        }
    }
}

impl std::str::FromStr for Init {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "xavier-normal" | "xavier" => Ok(Init::XavierNormal),
            "kaiming-normal" | "kaiming" => Ok(Init::KaimingNormal),
            _ => Err(format!("unknown init '{s}' (expected xavier-normal or kaiming-normal)")),
        }
    }
}
