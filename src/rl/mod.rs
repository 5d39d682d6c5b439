//! Reinforcement learning for the table-tennis task of thesis chapter 4 (issue 17):
//! perceptrons with their backward pass (`net`), PPO with the semantics of OpenAI
//! baselines' ppo2 (generalised advantage estimation, the clipped surrogate and value
//! losses and their gradient, `ppo`), Adam, clipping by the global norm and running
//! observation statistics (`optim`), the training loop over any environment (`train`), the
//! policy file (`policy`), a policy's evaluation on the table-tennis task (`eval`), and its
//! environments: the table-tennis episode, gymnasium's Pendulum-v1 and a free one for
//! timing (`envs`). `pam train-ppo` and `pam eval-policy` are its commands.

pub mod envs;
pub mod eval;
pub mod net;
pub mod optim;
pub mod policy;
pub mod ppo;
pub mod train;
