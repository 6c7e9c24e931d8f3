//! estimator: the particle filter and GMM belief compression. Not yet built: see issue 4.
