#!/bin/sh
# Reproduce schema/calibration/pa6_ensemble/pa6_m01.json to pa6_m19.json: the fit of make_pa6.sh run again (it lands on the
# shipped set to about 1e-6 relative) with --ensemble 19: 19 TNM parameter sets drawn from the fit's
# covariance (docs/tnm.md sec. 6), the material part of an eta interval (docs/critical-velocity.md).
# Run from the repository root after `make`. Takes about ten seconds.
set -eu
mkdir -p schema/calibration/pa6_ensemble
sed -e 's#--out schema/materials/pa6.json#--out /dev/null --ensemble 19 --ensemble-dir schema/calibration/pa6_ensemble#' \
  schema/calibration/make_pa6.sh | sh
