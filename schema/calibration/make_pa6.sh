#!/bin/sh
# Reproduce schema/materials/pa6.json: `polydep calibrate` on the PROVISIONAL PA6 targets (not measured
# curves; see the CSV's header and docs/tnm.md sec. 4) plus the measured scalars.
# Run from the repository root after `make`. Takes about a minute.
set -eu
build/polydep calibrate \
  --start schema/calibration/pa6_start.json \
  --data schema/calibration/pa6_provisional_targets_NOT_MEASURED.csv --compression \
  --fit mu_a,tau_hat_a,m_a,mu_bi,mu_bf,beta,tau_hat_b,m_b,mu_c,lambda_lock \
  --bound lambda_lock=1.7:8 \
  --kappa-total 5.9e9 --modulus 3e9 --density 1140 --max-iter 400 \
  --id pa6 --version 1.0.0-provisional \
  --name "PA6 (nylon 6), dry, TNM fitted to PROVISIONAL targets (not measured curves)" \
  --summary "PROVISIONAL. Fitted to provisional calibration targets, NOT to measured curves: no measured PA6 stress-strain curve was available to us. Targets: schema/calibration/pa6_provisional_targets_NOT_MEASURED.csv (docs/tnm.md sec. 4: dry PA6, uniaxial compression, true stress vs true strain at 1e-3, 1e-1, 1e3 and 5e3 /s, built by engineering judgement from datasheet facts and recalled literature values). Measured scalars: density 1.14 g/cm3, Young's modulus about 3 GPa dry, longitudinal wave speed about 2600 m/s (bulk modulus near 5.9 GPa under impact). Replace with your own test data via polydep calibrate (docs/tnm.md)." \
  --note "data_status=PROVISIONAL TARGETS, NOT MEASURED CURVES (tags L/D in the CSV)" \
  --note "density=1140 kg/m3 = 1.14 g/cm3, PA6 datasheet value (ISO 1183; for example BASF Ultramid B3S datasheet)" \
  --note "youngs_modulus=fit target 3 GPa: dry PA6 datasheet tensile modulus 2.8-3.3 GPa (pa6_data.md sec. 2.1, verified), taken as the small-strain modulus of the TNM" \
  --note "bulk_modulus=kappa set so that the total bulk modulus is 5.9 GPa: K = rho (cL^2 - 4/3 cs^2) with cL 2600 m/s (ultrasonic, verified), cs 1100 m/s (recalled), rho 1140 kg/m3 (pa6_data.md sec. 2.2); kappa_mode per_network, so kappa = K/3" \
  --note "lambda_lock=bounded below by 1.7 so network C stays clear of chain locking up to the element-deletion strain (von Mises true strain 1.0 gives chain stretch 1.41 in simple shear); the fit sits on that bound" \
  --note "thermal=the high-rate targets are adiabatic, the model is isothermal (temperature factors off): the fit folds adiabatic softening into isothermal parameters" \
  --note "failure_strain=1.0 von Mises true strain, the element-deletion criterion of the seed paper; eta_threshold 0.8 its deposition criterion" \
  --out schema/materials/pa6.json
