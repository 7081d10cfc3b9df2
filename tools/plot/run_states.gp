# vif: plot one run folder's states.csv (a `vif run` result, no ground truth needed):
# position (world), velocity (body), gyro and accelerometer biases, each with a
# ±3σ band from the covariance diagonal written beside the state.
#
# Usage:  gnuplot -c tools/plot/run_states.gp RUN_DIR [OUT.png]
#         (default OUT.png: RUN_DIR/states.png)
#
# states.csv columns: 1 t_ns, 2-4 p_W_B, 5-7 v_B, 8-11 q_W_B (w,x,y,z), 12-14 w_B,
# 15-17 b_g, 18-20 b_a, then the variances 21-23 p, 24-26 v, 27-29 theta, 30-32 w,
# 33-35 b_g, 36-38 b_a (see `vif run --help`). `vif compare` writes its own,
# ground-truth plots; this script is for runs without ground truth.

if (ARGC < 1) {
  print "usage: gnuplot -c run_states.gp RUN_DIR [OUT.png]"
  exit status 2
}
run_dir = ARG1
data = run_dir . "/states.csv"
out = (ARGC >= 2) ? ARG2 : run_dir . "/states.png"

set datafile separator ","
set datafile commentschars "#"
stats data using 1 nooutput
t0 = STATS_min

if (strstrt(GPVAL_TERMINALS, "pngcairo") > 0) {
  set terminal pngcairo size 1500,1100 font "sans,10" noenhanced
} else {
  set terminal png size 1500,1100 noenhanced
}
set encoding utf8
set output out
set grid
set key top left opaque
set autoscale xfix

# One panel: state column c with ±3σ from variance column vc, scaled by k.
band(vc, k) = 3 * k * sqrt(column(vc))
names = "p_x p_y p_z v_x v_y v_z b_g,x b_g,y b_g,z b_a,x b_a,y b_a,z"
units = "m m m m/s m/s m/s rad/s rad/s rad/s m/s^2 m/s^2 m/s^2"
state_col(i) = (i <= 6) ? i + 1 : i + 8
var_col(i) = (i <= 6) ? 20 + i : 26 + i

set multiplot layout 4,3 title "vif run: " . run_dir . " (band: ±3σ from the filter covariance)"
do for [i = 1:12] {
  if (i > 9) { set xlabel "t (s)" } else { unset xlabel }
  set ylabel word(names, i) . " (" . word(units, i) . ")"
  plot data using (($1 - t0) * 1e-9):(column(state_col(i)) - band(var_col(i), 1)):(column(state_col(i)) + band(var_col(i), 1)) \
         with filledcurves fc rgb "#f6c9c4" fs solid 1.0 noborder title "±3σ", \
       "" using (($1 - t0) * 1e-9):state_col(i) with lines lw 1.5 lc rgb "#1f77b4" title "estimate"
}
unset multiplot
print "wrote " . out
