//! Shards: which runs of a sweep one part of a batch job holds.

use anyhow::{ensure, Context, Result};
use serde::{Deserialize, Serialize};

/// Which part of a sweep to run: the runs with `(id + floor(id / count)) mod count = index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This part, from 0 to `count - 1`.
    pub index: usize,
    /// The number of parts.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        let (k, n) = s
            .split_once('/')
            .with_context(|| format!("--shard {s}: expected K/N"))?;
        Shard::new(k.trim().parse()?, n.trim().parse()?)
    }
}

impl Shard {
    /// Shard `index` of `count`; fails unless `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Self> {
        ensure!(
            count >= 1 && index < count,
            "shard {index}/{count}: need 0 <= K < N"
        );
        Ok(Self { index, count })
    }

    /// The shard from the batch system's environment, if any: a Slurm job array
    /// (`SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN` of `SLURM_ARRAY_TASK_COUNT`) or a
    /// Kubernetes indexed Job (`JOB_COMPLETION_INDEX` of `count`, given on the command line).
    pub fn from_env(
        env: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<Option<Self>> {
        let num = |name: &str| -> Result<Option<usize>> {
            env(name)
                .map(|v| v.trim().parse().with_context(|| format!("{name} = {v}")))
                .transpose()
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let n = match num("SLURM_ARRAY_TASK_COUNT")? {
                Some(n) => n,
                None => count.context(
                    "SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT; give --shards N",
                )?,
            };
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            ensure!(
                id >= min,
                "SLURM_ARRAY_TASK_ID {id} < SLURM_ARRAY_TASK_MIN {min}"
            );
            return Shard::new(id - min, n).map(Some);
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let n = count
                .context("JOB_COMPLETION_INDEX is set: give the Job's completions as --shards N")?;
            return Shard::new(index, n).map(Some);
        }
        Ok(None)
    }

    /// Whether run `id` belongs to this shard.
    pub fn contains(&self, id: usize) -> bool {
        (id + id / self.count) % self.count == self.index
    }
}
