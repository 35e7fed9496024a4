# The emulated rig's parameter uncertainty, for `rigctl montecarlo --dist rig_uncertainty`
# (rig_core/rig_core/study/montecarlo.py says what each form means and how a run's draw
# is made). Every key is a parameter of config/rig.yaml; `source` is its label there
# (checked: a wrong label is refused), so the calibrated ones say so.
#
#   uniform:   {low, high}      normal: {mean, std}      lognormal: {median, sigma}
#   step:      the draw rounded to a multiple of it (a delay is whole sample periods)
#
# A draw the core refuses (a value outside its parameter's range) is rejected and
# counted, not run; the statistics are over the rigs that exist.
description: "the rig's calibrated friction and inertia, its converter delay, and the SMC's Table 1 estimates within their bounds"
distributions:
  # CALIBRATED: not in the paper (it takes them from its refs [17, 42]); chosen here
  # to reproduce its qualitative results, so the least known: +-15 % (1 sigma) on the
  # inertia, +-6 % on the friction coefficients.
  plant.J_b: {dist: lognormal, median: 0.9, sigma: 0.15, source: calibrated}
  bit.mu_s: {dist: normal, mean: 0.35, std: 0.02, source: calibrated}
  bit.mu_k: {dist: normal, mean: 0.175, std: 0.01, source: calibrated}
  # paper, Sec. 6: the frequency converter's 0.4 s, +-0.1 s (whole 10 ms samples).
  actuator.delay_s: {dist: uniform, low: 0.3, high: 0.5, step: 0.01, source: paper}
  # paper, Table 1: the SMC's estimates. It is designed for |estimate - true| within
  # the table's bounds eps_*: each estimate uniform over true +- eps about the rig's
  # values (c_t 11.38 +- 3, k_d 10 +- 5, J_t 13.93 +- 2, c_d 0.005 +- 0.00255).
  controller.c_t_hat: {dist: uniform, low: 8.38, high: 14.38, source: paper}
  controller.k_d_hat: {dist: uniform, low: 5.0, high: 15.0, source: paper}
  controller.J_t_hat: {dist: uniform, low: 11.93, high: 15.93, source: paper}
  controller.c_d_hat: {dist: uniform, low: 0.00245, high: 0.00755, source: paper}
