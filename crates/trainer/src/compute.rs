//! Where the networks run: burn's CPU backend (flex, always built) or one of its GPU backends,
//! each behind a cargo feature of this crate (`wgpu`, `cuda`).
//!
//! The choice is the process's, not the run's: it is not part of [`crate::config::RunConfig`],
//! so a run started on one device is resumed or evaluated on another (a checkpoint holds
//! tensor values, never device handles). The run manifest records it per session.
//!
//! ```
//! use trainer::compute::Compute;
//! let cpu: Compute = "cpu".parse()?;
//! assert_eq!(cpu, Compute::Cpu);
//! assert!(cpu.device().is_ok());
//! // A backend this build lacks is a clear error, not a panic.
//! if !Compute::Cuda.is_built() {
//!     assert!(Compute::Cuda.device().unwrap_err().to_string().contains("--features cuda"));
//! }
//! # Ok::<(), trainer::Error>(())
//! ```

use std::fmt;
use std::str::FromStr;

use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// A compute device for training and evaluation (`--device` on the command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compute {
    /// burn's flex backend on the CPU (the default; always built).
    #[default]
    Cpu,
    /// burn's wgpu backend: the first adapter wgpu picks (Vulkan, Metal, DX12; a software
    /// Vulkan driver such as mesa's lavapipe counts). Needs the `wgpu` feature.
    Wgpu,
    /// burn's CUDA backend on GPU 0. Needs the `cuda` feature and an NVIDIA driver.
    Cuda,
}

impl Compute {
    /// Every device, in the order the command line lists them.
    pub const ALL: [Compute; 3] = [Compute::Cpu, Compute::Wgpu, Compute::Cuda];

    /// The name on the command line and in the manifest.
    pub fn name(self) -> &'static str {
        match self {
            Compute::Cpu => "cpu",
            Compute::Wgpu => "wgpu",
            Compute::Cuda => "cuda",
        }
    }

    /// Whether this build has the backend (its cargo feature was on).
    pub fn is_built(self) -> bool {
        match self {
            Compute::Cpu => true,
            Compute::Wgpu => cfg!(feature = "wgpu"),
            Compute::Cuda => cfg!(feature = "cuda"),
        }
    }

    /// The burn device, without autodiff; opened and checked with one small tensor, so that a
    /// machine without an adapter or a driver is an error here rather than a panic inside the
    /// first worker.
    ///
    /// # Errors
    /// [`Error::Config`] when the backend was not built in or the device cannot be opened.
    pub fn device(self) -> Result<Device> {
        let device = self.open()?;
        let probe = device.clone();
        let ok = std::panic::catch_unwind(move || {
            let t = Tensor::<1>::from_data([1.0f32, 2.0], &probe);
            t.sum().into_scalar::<f32>()
        });
        match ok {
            Ok(v) if (v - 3.0).abs() < 1e-6 => Ok(device),
            Ok(v) => Err(Error::Config(format!(
                "device {self}: a test sum gave {v} instead of 3"
            ))),
            Err(panic) => Err(Error::Config(format!(
                "device {self} could not be opened: {}",
                panic_message(&panic)
            ))),
        }
    }

    fn open(self) -> Result<Device> {
        match self {
            Compute::Cpu => Ok(Device::flex()),
            #[cfg(feature = "wgpu")]
            Compute::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
            #[cfg(feature = "cuda")]
            Compute::Cuda => Ok(Device::cuda(0)),
            #[allow(
                unreachable_patterns,
                reason = "with every GPU feature on, every device has its arm"
            )]
            other => Err(Error::Config(format!(
                "device {other}: this objnav was built without it; rebuild with \
                 `cargo build --release -p objnav --features {other}`"
            ))),
        }
    }
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "the backend panicked".to_string()
    }
}

impl fmt::Display for Compute {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Compute {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Compute::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| Error::Config(format!("unknown device {s:?} (cpu, wgpu or cuda)")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_ones_are_named_in_the_error() {
        for c in Compute::ALL {
            assert_eq!(c.name().parse::<Compute>().expect("parses"), c);
            assert_eq!(c.to_string(), c.name());
        }
        let e = "tpu".parse::<Compute>().expect_err("unknown").to_string();
        assert!(e.contains("\"tpu\"") && e.contains("wgpu"), "{e}");
    }

    #[test]
    fn the_cpu_is_always_built_and_opens() {
        assert!(Compute::Cpu.is_built());
        assert!(Compute::Cpu.device().is_ok());
        assert_eq!(Compute::default(), Compute::Cpu);
    }

    #[test]
    fn a_backend_left_out_of_the_build_says_which_feature_brings_it() {
        for c in [Compute::Wgpu, Compute::Cuda] {
            if !c.is_built() {
                let e = c.device().expect_err("not built").to_string();
                assert!(e.contains(&format!("--features {c}")), "{e}");
            }
        }
    }
}
