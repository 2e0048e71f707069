# Numerical settings of a run. Resolution defaults are chosen by the convergence
# study in docs/validation.md (halving dt or the element length changes mean and
# sigma by < 1 %), not by the validation ranges.
# Limits (cpvt_env/sanity.py, README "Numerical limits"): time_step_s must be below
# 1 / (2 filter.cutoff_Hz) = 0.025 s, or the analysis low-pass cannot be applied (refused);
# above 1 ms (time_step_s) or with elements longer than 1 m a ResolutionWarning says the run
# is outside the converged range; a run whose memory estimate (mesh from element_length_m
# and the catenary, steps from the line length / (speed x time_step_s)) exceeds the memory
# available (or CPVT_MEMORY_LIMIT_GB) is refused before anything is built.
time_step_s: 0.001            # s; convergence study, docs/validation.md (converged: <= 1 ms; must be < 0.025 s for the 20 Hz filter)
element_length_m: 0.5         # m, upper bound; supports and droppers always fall on nodes; convergence study (converged: elements <= 1 m)
spectral_radius: 0.8          # -, generalized-alpha rho_inf; assumption: mild numerical dissipation of spurious high modes
contact_stiffness_N_per_m: 50000.0   # N/m penalty stiffness; EN 50318 reference (domain notes §1)
start_offset_m: 0.0           # m from the first anchor where the pantograph starts (static equilibrium there)
analysis:
  first_span: null            # 1-based; null = the two central spans (EN 50318 practice, domain notes §1)
  last_span: null
filter:
  cutoff_Hz: 20.0             # Hz; EN 50317/50318 low-pass of the contact force
  order: 4                    # Butterworth order; assumption: 4th order applied forward and backward (zero phase); sensitivity in docs/validation.md
  zero_phase: true            # forward-backward filtering (EN 50318 asks for no phase shift)
