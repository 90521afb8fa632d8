//! Nonlinear MPC (real-time iterations on the full model).
