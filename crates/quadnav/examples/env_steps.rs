//! Steps `NavEnv` on the corridor a fixed number of times (rpm action at hover, autoresets), for
//! counting an env-step's instructions: `valgrind --tool=callgrind
//! target/release/examples/env_steps 20000` and divide the total by the steps. A fixed workload,
//! unlike criterion's timed loops, so counts compare across versions.

use std::path::Path;
use std::sync::Arc;

use quadnav::env::{EnvConfig, NavEnv};
use quadnav::Scenario;

fn main() -> anyhow::Result<()> {
    let steps: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(20_000);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/corridor.toml");
    let scn = Arc::new(Scenario::load(&path)?);
    let mut env = NavEnv::new(scn, EnvConfig::default())?;
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(0), &mut obs)?;
    let mut ended = 0;
    for _ in 0..steps {
        let r = env.step(&[0.0; 4], &mut obs)?;
        if r.terminated || r.truncated {
            ended += 1;
            env.reset(None, &mut obs)?;
        }
    }
    println!(
        "{steps} env-steps, {ended} episodes ended, last x = {}",
        obs[0]
    );
    Ok(())
}
