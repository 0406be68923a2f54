//! An external controller behind a URL: `servoarena eval --controller http://...` posts every
//! observation and takes the action from the answer. The body is
//! `{"observation": [..], "new_episode": bool, "episode": i}` (the observation vector gymnasium
//! agents see, physical units), the answer `{"action": [..]}` in the env's physical units.

use servoarena_env::{
    control::{Controller, Task},
    episode::Observation,
};

pub struct RemotePolicy {
    url: String,
    agent: ureq::Agent,
    new_episode: bool,
    episode: usize,
    started: bool,
    dim: usize,
}

impl RemotePolicy {
    pub fn new(url: &str) -> Self {
        let agent = ureq::Agent::config_builder()
            .timeout_global(Some(std::time::Duration::from_secs(30)))
            .build()
            .into();
        Self {
            url: url.to_string(),
            agent,
            new_episode: false,
            episode: 0,
            started: false,
            dim: 0,
        }
    }
}

impl Controller for RemotePolicy {
    fn name(&self) -> String {
        self.url.clone()
    }

    fn reset(&mut self, task: &Task) -> Result<(), String> {
        // The episodes of a suite run one after another through one policy.
        self.episode = if self.started { self.episode + 1 } else { 0 };
        self.started = true;
        self.new_episode = true;
        self.dim = task.action_bounds.len();
        Ok(())
    }

    fn act(&mut self, obs: &Observation) -> Result<Vec<f64>, String> {
        let body = serde_json::json!({
            "observation": obs.vector(),
            "new_episode": self.new_episode,
            "episode": self.episode,
        });
        let answer: serde_json::Value = self
            .agent
            .post(&self.url)
            .send_json(&body)
            .map_err(|e| format!("the policy at {} failed: {e}", self.url))?
            .body_mut()
            .read_json()
            .map_err(|e| format!("the policy at {} did not answer JSON: {e}", self.url))?;
        let action: Vec<f64> = answer
            .get("action")
            .and_then(|a| serde_json::from_value(a.clone()).ok())
            .ok_or_else(|| format!("the policy at {} did not answer {{\"action\": [..]}}", self.url))?;
        if action.len() != self.dim {
            return Err(format!(
                "the policy sent {} action components, the env takes {}",
                action.len(),
                self.dim
            ));
        }
        self.new_episode = false;
        Ok(action)
    }
}
