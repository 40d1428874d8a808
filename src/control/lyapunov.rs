//! Continuous Lyapunov equation Aᵀ Q + Q A = −P (eq. 4.17), for any size.
