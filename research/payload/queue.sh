#!/usr/bin/env bash
# Every flight of docs/payload.md, one at a time (the machine's two cores are shared): ~25 min here.
#   bash research/payload/queue.sh          (then spectra.py, figures.py, table.py)
# Each line appends its summary to research/payload/runs.jsonl and writes research/payload/out/LABEL.{npz,json}.
# Labels: m* the reproduction preset at a true mass (x 2 kg), rep_* its I_y corners; pay_* the payload extension
# (inner reference model 6 rad/s, damping 0.4: K_P_inner=36 K_D_inner=4.8); z6_* 6 rad/s with damping 0.6; w5z6_*,
# w5z72_* 5 rad/s with damping 0.6, 0.72; dz_off_* (58) without its dead zone; full_* cases 4/5 'full'; kg* K_g(t0);
# *h5_* at 5 ms.
set -euo pipefail
cd "$(dirname "$0")"
R="../../.venv/bin/python runs.py"
$R nominal
$R m0.8 --mass 0.8
$R m0.9 --mass 0.9
$R m1.1 --mass 1.1
$R m1.2 --mass 1.2
$R z6_m0.8_I1.2 --mass 0.8 --inertia 1.2 K_P_inner=36 K_D_inner=7.2
$R z6_m0.8_I0.8 --mass 0.8 --inertia 0.8 K_P_inner=36 K_D_inner=7.2
$R z6_m1.2_I1.2 --mass 1.2 --inertia 1.2 K_P_inner=36 K_D_inner=7.2
$R z6_m1.2_I0.8 --mass 1.2 --inertia 0.8 K_P_inner=36 K_D_inner=7.2
$R z6_m1.0_I1.0 K_P_inner=36 K_D_inner=7.2
$R z6_m0.9_I1.0 --mass 0.9 K_P_inner=36 K_D_inner=7.2
$R dz_off_m1.0 eps_X=1e-09 eps_Z=1e-09
$R dz_off_m0.9 --mass 0.9 eps_X=1e-09 eps_Z=1e-09
$R full_m1.0 --full-thrust
$R full_m0.9 --mass 0.9 --full-thrust
$R full_m0.8 --mass 0.8 --full-thrust
$R kg1e-4_m0.9 --mass 0.9 K_g0_scale=0.0001
$R kg1e-4_m1.0 K_g0_scale=0.0001
$R kg3e-3_m1.0 K_g0_scale=0.003
$R rep_m0.8_I1.2 --mass 0.8 --inertia 1.2
$R rep_m0.8_I0.8 --mass 0.8 --inertia 0.8
$R rep_m1.2_I1.2 --mass 1.2 --inertia 1.2
$R rep_m1.2_I0.8 --mass 1.2 --inertia 0.8
$R z6_m1.0_I0.8 --inertia 0.8 K_P_inner=36 K_D_inner=7.2
$R z6_m1.0_I1.2 --inertia 1.2 K_P_inner=36 K_D_inner=7.2
$R z6_m0.9_I1.2 --mass 0.9 --inertia 1.2 K_P_inner=36 K_D_inner=7.2
$R z6_m1.1_I1.0 --mass 1.1 K_P_inner=36 K_D_inner=7.2
$R w5z72_m0.8_I1.2 --mass 0.8 --inertia 1.2 K_P_inner=25 K_D_inner=7.2
$R w5z72_m0.8_I0.8 --mass 0.8 --inertia 0.8 K_P_inner=25 K_D_inner=7.2
$R w5z72_m1.2_I1.2 --mass 1.2 --inertia 1.2 K_P_inner=25 K_D_inner=7.2
$R w5z72_m1.2_I0.8 --mass 1.2 --inertia 0.8 K_P_inner=25 K_D_inner=7.2
$R w5z72_m1.0_I1.0 K_P_inner=25 K_D_inner=7.2
$R w5z6_m0.8_I1.2 --mass 0.8 --inertia 1.2 K_P_inner=25 K_D_inner=6
$R pay_m0.8_I1.2 --mass 0.8 --inertia 1.2 K_P_inner=36 K_D_inner=4.8
$R w5z6_m0.8_I0.8 --mass 0.8 --inertia 0.8 K_P_inner=25 K_D_inner=6
$R pay_m0.8_I0.8 --mass 0.8 --inertia 0.8 K_P_inner=36 K_D_inner=4.8
$R w5z6_m1.2_I1.2 --mass 1.2 --inertia 1.2 K_P_inner=25 K_D_inner=6
$R pay_m1.2_I1.2 --mass 1.2 --inertia 1.2 K_P_inner=36 K_D_inner=4.8
$R w5z6_m1.2_I0.8 --mass 1.2 --inertia 0.8 K_P_inner=25 K_D_inner=6
$R pay_m1.2_I0.8 --mass 1.2 --inertia 0.8 K_P_inner=36 K_D_inner=4.8
$R w5z6_m1.0_I1.0 K_P_inner=25 K_D_inner=6
$R pay_m1.0_I1.0 K_P_inner=36 K_D_inner=4.8
$R z6h5_m0.8_I1.2 --mass 0.8 --inertia 1.2 --step 0.005 K_P_inner=36 K_D_inner=7.2
$R z6h5_m0.8_I0.8 --mass 0.8 --inertia 0.8 --step 0.005 K_P_inner=36 K_D_inner=7.2
$R z6h5_m1.2_I1.2 --mass 1.2 --inertia 1.2 --step 0.005 K_P_inner=36 K_D_inner=7.2
$R z6h5_m1.2_I0.8 --mass 1.2 --inertia 0.8 --step 0.005 K_P_inner=36 K_D_inner=7.2
$R z6h5_m1.0_I1.0 --step 0.005 K_P_inner=36 K_D_inner=7.2
$R z6_m0.7_I1.2 --mass 0.7 --inertia 1.2 K_P_inner=36 K_D_inner=7.2
$R z6_m1.3_I1.2 --mass 1.3 --inertia 1.2 K_P_inner=36 K_D_inner=7.2
$R z6kg_m0.8_I1.2 --mass 0.8 --inertia 1.2 K_P_inner=36 K_D_inner=7.2 K_g0_scale=0.0001
$R z6_m0.75_I1.2 --mass 0.75 --inertia 1.2 K_P_inner=36 K_D_inner=7.2
$R pay_m0.75_I1.2 --mass 0.75 --inertia 1.2 K_P_inner=36 K_D_inner=4.8
$R pay_m0.7_I1.2 --mass 0.7 --inertia 1.2 K_P_inner=36 K_D_inner=4.8
$R pay_m0.9_I1.0 --mass 0.9 K_P_inner=36 K_D_inner=4.8
$R pay_m1.1_I1.0 --mass 1.1 K_P_inner=36 K_D_inner=4.8
$R pay_m1.0_I0.8 --inertia 0.8 K_P_inner=36 K_D_inner=4.8
$R pay_m1.0_I1.2 --inertia 1.2 K_P_inner=36 K_D_inner=4.8
$R pay_m0.9_I1.2 --mass 0.9 --inertia 1.2 K_P_inner=36 K_D_inner=4.8
$R pay_m1.3_I1.2 --mass 1.3 --inertia 1.2 K_P_inner=36 K_D_inner=4.8
$R pay_m0.7_I0.8 --mass 0.7 --inertia 0.8 K_P_inner=36 K_D_inner=4.8
$R payh5_m0.8_I1.2 --mass 0.8 --inertia 1.2 --step 0.005 K_P_inner=36 K_D_inner=4.8
$R payh5_m0.8_I0.8 --mass 0.8 --inertia 0.8 --step 0.005 K_P_inner=36 K_D_inner=4.8
$R payh5_m1.2_I1.2 --mass 1.2 --inertia 1.2 --step 0.005 K_P_inner=36 K_D_inner=4.8
$R payh5_m1.2_I0.8 --mass 1.2 --inertia 0.8 --step 0.005 K_P_inner=36 K_D_inner=4.8
$R payh5_m1.0_I1.0 --step 0.005 K_P_inner=36 K_D_inner=4.8
$R payfull_m0.8_I1.2 --mass 0.8 --inertia 1.2 --full-thrust K_P_inner=36 K_D_inner=4.8
$R paydz_m0.8_I1.2 --mass 0.8 --inertia 1.2 eps_X=1e-09 eps_Z=1e-09 K_P_inner=36 K_D_inner=4.8
$R paywo_khat0 K_hat0_scale=0 K_P_inner=36 K_D_inner=4.8
$R paywo_kg0 K_g0_scale=0.5 K_P_inner=36 K_D_inner=4.8
$R paywo_q Q[1]=1 Q_transient[1]=1 Q[2]=1 Q_transient[2]=1 Q[3]=1 Q_transient[3]=1 Q[4]=1 Q_transient[4]=1 Q[5]=1 Q_transient[5]=1 Q[6]=1 Q_transient[6]=1 K_P_inner=36 K_D_inner=4.8
