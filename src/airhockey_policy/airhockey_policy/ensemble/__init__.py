"""Multi-strategy ensemble: score estimate (estimator), selection rules (rules), the policy."""
