//! policy-host: DQN inference and training. Not yet built: see issue 5.
