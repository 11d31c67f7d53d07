# Shell fragments of controller settings used by the exploration runs (research/vb/sim.py arguments).
W1="Q_LQR[1]=100 Q_LQR[2]=0.01 Q_LQR[3]=0.25 Q_LQR[4]=11.11 Q_LQR[5]=1 Q_LQR[6]=0.04 Q_LQR[7]=1 Q_LQR[8]=0.04 Q_LQR[9]=1 R_LQR[1]=4 R_LQR[2]=0.04 R_LQR[3]=0.04"
E="design_model=thrust-coupled A_tilde_transient_source=shifted-lqr pitch_dead_zone=zero-thrust output_y=physical integral_start=zero"
qtr() { for i in 1 2 3 4 5 6 7 8 9; do printf "Q_tilde_transient[%d]=%s " $i $1; done; }
# chain design (s + 2)^n per chain, r_1 = 1e-6 (research/vb/polydesign.py)
W2="Q_LQR[1]=0.00153978 Q_LQR[2]=0.0680992 Q_LQR[3]=256 Q_LQR[4]=1.024 Q_LQR[5]=0.128 Q_LQR[6]=0.085124 Q_LQR[7]=192 Q_LQR[8]=0.042562 Q_LQR[9]=48 R_LQR[1]=1 R_LQR[2]=1e-06 R_LQR[3]=1 transient_shift=1.1"
