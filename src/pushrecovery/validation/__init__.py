"""Validation against human data (paper §7.2-7.3).

``torque_limits``: Anderson et al. (2007) maximum voluntary joint torques T(θ, ω) and the
check that simulated hip, knee and ankle torques stay under them (the paper's Fig. 10).
``metrics``: step-trigger confusion matrix, displacement errors, SPM{t} two-sample tests
on time-normalised curves (Figs. 11-12), and their plots.
"""
