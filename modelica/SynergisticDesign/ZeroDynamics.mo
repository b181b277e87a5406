within SynergisticDesign;
model ZeroDynamics "Zero dynamics on y = r_y, alpha(x) xdd + beta(x) xd^2 + gamma(x) = 0, with the design costs J1, J2"
  extends SynergisticDesign.Interfaces.PartialMechanismParameters(theta4_rest = Functions.bottomSpringRestAngle({x_c, r_y}, {A_x, A_y}, {B_x, B_y}, {l_1, l_2, l_3, l_4}), q4_rest = Functions.topSpringRestAngle({x_c, r_y}, {A_x, A_y}, {B_x, B_y}, {l_1, l_2, l_3, l_4}));
  extends SynergisticDesign.Icons.Linkage;
  parameter SI.Position x_c(min = -10, max = 10) = -0.0125 "Centre of the reference stroke r_x; the search for x0 starts there, and the springs are unloaded there by default";
  parameter SI.Position amplitude(min = -1, max = 1) = -0.011 "Signed amplitude A of r_x = x_c + A cos(2 pi t / T_r) (negative: start at the left end)";
  parameter SI.Period T_r(min = 1e-3, max = 1e3) = 0.4579 "Period of the reference";
  parameter SI.Position r_y(min = -10, max = 10) = 0.175 "Constant reference height: the virtual constraint y = r_y";
  parameter Units.PositionCostRate Q_x(max = 1e12) = 100 "Weight of the position error eps_1^2 in the running cost" annotation(Dialog(group = "Cost weights"));
  parameter Units.VelocityCostRate Q_v(max = 1e12) = 100 "Weight of the velocity error eps_2^2 in the running cost" annotation(Dialog(group = "Cost weights"));
  parameter Units.InputEnergyWeight R(max = 1e12) = 10 "Weight of the input energy in J1" annotation(Dialog(group = "Cost weights"));
  parameter Units.PositionCostWeight S_x(max = 1e12) = 10 "Terminal weight of eps_1(t)^2" annotation(Dialog(group = "Cost weights"));
  parameter Units.VelocityCostWeight S_v(max = 1e12) = 10 "Terminal weight of eps_2(t)^2" annotation(Dialog(group = "Cost weights"));
  parameter Units.PositionCostWeight L_b(max = 1e12) = 200 "Mass penalty weight on (delta_b - delta_min)^2 in J2" annotation(Dialog(group = "Cost weights"));
  parameter Units.PositionCostWeight L_t(max = 1e12) = 200 "Mass penalty weight on (delta_t - delta_min)^2 in J2" annotation(Dialog(group = "Cost weights"));
  parameter SI.Length delta_min(min = 0, max = 1) = 0.01 "Depth at which the mass penalty of J2 vanishes" annotation(Dialog(group = "Cost weights"));
  parameter Real alpha_margin_min(min = 0, max = 1) = 0 "Reject the design (ill-conditioned) when min |alpha| / max |alpha| over the orbit falls below this (0: no minimum; accept_error decides)" annotation(Dialog(group = "Conditioning"));
  parameter Real dyad_margin_min(min = Constants.sinMin, max = 1) = Constants.sinMin "Reject the design when |sin q2| or |sin q4| on the orbit falls below this (a dyad near its dead point)" annotation(Dialog(group = "Conditioning"));
  output SI.Position x(start = x_c + amplitude, fixed = true) "Zero-dynamics position xbar";
  output SI.Velocity xdot(start = 0, fixed = true) "Zero-dynamics velocity xbar'";
  output SI.Torque tau "Feedforward torque tau_0 on the orbit (perfect tracking of y = r_y)";
  output SI.Position r_x "Reference r_x";
  output SI.Velocity r_xdot "Reference velocity r_x'";
  output Units.Dimensionless accuracy(start = 0, fixed = false) "Integral of eps' Q eps from 0 to t plus the terminal term eps(t)' S eps(t)";
  output Units.InputEnergy energy(start = 0, fixed = true) "Integral of tau^2 from 0 to t";
  output Units.Dimensionless J1 "accuracy + R energy (paper eq. 13 at t = T_r)";
  output Units.Dimensionless J2 "J1 + delta' L delta, delta = (delta_b, delta_t) - delta_min (paper eq. 14)";
  output SI.Mass mass "Total moving mass m1 + m2 + m3 + m4";
  output SI.Mass m3 "Mass of link 3 at depth delta_t";
  output SI.Mass m4 "Mass of link 4 at depth delta_b";
  output Units.SquaredFrequency Omega "d/dx (gamma/alpha) at x0: the zero dynamics has a centre at (x0, 0) if Omega > 0";
  output SI.Position x0 "Equilibrium of the zero dynamics, gamma(x0) = 0";
protected
  Real alpha "Coefficient of xdd (Bperp = (B2, -B1) normalisation)";
  Real beta "Coefficient of xd^2";
  Real gamma "Spring term";
  Real sin_q2 "|sin q2| of the dyad A-C-D on y = r_y";
  Real sin_q4 "|sin q4| of the dyad B-E-D on y = r_y";
  SI.Acceleration r_xddot "Second time derivative of r_x";
  Real eps[2] "Tracking error (x - r_x in m, xdot - r_xdot in m/s)";
  Real epsdot[2] "Time derivative of eps";
  final parameter SI.AngularVelocity w = 2*Constants.pi/T_r "Angular frequency of the reference";
  final parameter SI.Position x_centre(fixed = false) "Equilibrium x0";
  final parameter Units.SquaredFrequency Omega_centre(fixed = false) "Omega at x0";
  final parameter Real alpha_start(fixed = false) "alpha at the start x_c + amplitude: alpha keeps its sign";
  final parameter Real beta_start(fixed = false) "beta at the start";
  final parameter Real gamma_start(fixed = false) "gamma at the start";
initial equation
  accuracy = S_x*eps[1]^2 + S_v*eps[2]^2;
  // once per run: the coefficients at the start, and Newton on gamma from the stroke centre
  (alpha_start, beta_start, gamma_start) = Functions.zeroDynamicsCoefficients(x_c + amplitude, r_y, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
  (x_centre, Omega_centre) = Functions.zeroDynamicsCentre(x_c, r_y, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
equation
  // the domain N of the minimal form along the orbit, and alpha away from zero
  (sin_q2, sin_q4) = Functions.dyadSines({x, r_y}, rA, rB, l);
  assert(sin_q2 >= dyad_margin_min, "dyad A-C-D near its dead point at x = " + String(x) + ": |sin q2| < dyad_margin_min = " + String(dyad_margin_min));
  assert(sin_q4 >= dyad_margin_min, "dyad B-E-D near its dead point at x = " + String(x) + ": |sin q4| < dyad_margin_min = " + String(dyad_margin_min));
  assert(abs(alpha_start) > 0, "start (x, y) = (x_c + amplitude, r_y) = (" + String(x_c + amplitude) + ", " + String(r_y) + ") is outside the domain N: alpha = 0 (g_y = 0)");
  // alpha keeps its sign and |alpha| >= alpha_margin_min |alpha(start)|, without a division.
  // The FMU takes the largest |alpha| on the swept interval as the reference (>= |alpha(start)|),
  // so it rejects every design this assert rejects.
  assert(alpha*alpha_start >= alpha_margin_min*alpha_start^2, "ill-conditioned design: |alpha| falls below alpha_margin_min = " + String(alpha_margin_min) + " of its start value at x = " + String(x) + " (g_y -> 0)");
  // zero dynamics (paper sec. 3)
  der(x) = xdot;
  (alpha, beta, gamma) = Functions.zeroDynamicsCoefficients(x, r_y, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
  alpha*der(xdot) + beta*xdot^2 + gamma = 0;
  tau = Functions.zeroDynamicsTorque(x, xdot, r_y, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
  // reference and running costs (docs/case_study.md sec. 6.1-6.2, t* = 0 so s = t)
  r_x = x_c + amplitude*cos(w*time);
  r_xdot = -amplitude*w*sin(w*time);
  r_xddot = -amplitude*w^2*cos(w*time);
  eps = {x - r_x, xdot - r_xdot};
  epsdot = {xdot - r_xdot, der(xdot) - r_xddot};
  // accuracy carries the terminal term eps(t)' S eps(t) through its derivative, so that it
  // equals the definition of docs/case_study.md sec. 6.2 whenever the run is stopped (at T_r: the accuracy part of J1)
  der(accuracy) = Q_x*eps[1]^2 + Q_v*eps[2]^2 + 2*(S_x*eps[1]*epsdot[1] + S_v*eps[2]*epsdot[2]);
  der(energy) = tau^2;
  J1 = accuracy + R*energy;
  J2 = J1 + L_b*(delta_b - delta_min)^2 + L_t*(delta_t - delta_min)^2;
  // design quantities that depend on the parameters only
  mass = sum(m);
  m3 = m[3];
  m4 = m[4];
  x0 = x_centre;
  Omega = Omega_centre;
  annotation(experiment(StartTime = 0, StopTime = 0.4579, Interval = 0.004579, Tolerance = 2e-10), Documentation(info = "<html>
<p>The internal dynamics of the mechanism under perfect tracking of the virtual holonomic
constraint y = r_y (docs/case_study.md sec. 5-6), kept by the feedforward torque tau = tau_0(x, xdot):</p>
<pre>
  alpha(x) xdd + beta(x) xd^2 + gamma(x) = 0,   x(0) = x_c + amplitude, xd(0) = 0,
</pre>
<p>with alpha, beta, gamma the projections of the minimal form on Bperp = (B2, -B1). Along the
run it integrates the costs of the design (paper eqs. 13-14) against the reference
r_x(t) = x_c + amplitude cos(2 pi t / T_r):</p>
<pre>
  J1 = int_0^t (Q_x eps1^2 + Q_v eps2^2) ds + S_x eps1(t)^2 + S_v eps2(t)^2 + R int_0^t tau^2 ds
  J2 = J1 + L_b (delta_b - delta_min)^2 + L_t (delta_t - delta_min)^2
</pre>
<p>Simulate over one period [0, T_r] (the experiment annotation: 0.4579 s at a tolerance of
2e-10, the FMU's default experiment): J1 and J2 at t = T_r are the design costs. The costs are
dimensionless; see <a href=\"modelica://SynergisticDesign.Units\">Units</a> for the units of the
weights.</p>
<p>At initialisation the model finds the equilibrium x0 of the zero dynamics (Newton on gamma from
x_c, <a href=\"modelica://SynergisticDesign.Functions.zeroDynamicsCentre\">Functions.zeroDynamicsCentre</a>)
and Omega = d/dx(gamma/alpha) at x0: Omega &gt; 0 means a centre, i.e. periodic orbits.</p>
<p>Domain and conditioning: the orbit must keep both dyads away from their dead points
(|sin q2|, |sin q4| &ge; dyad_margin_min, at least 0.02 on y = r_y) and alpha its sign
(|alpha| &ge; alpha_margin_min |alpha(start)|, alpha_margin_min = 0 by default: near alpha = 0,
i.e. g_y = 0, the feedforward torque spikes). The model asserts both; the FMU rejects the
design with the same thresholds, measuring alpha against its largest value on the orbit, and
also where the estimated error of its costs exceeds accept_error; it reports the margins it
reached (alpha_margin, dyad_margin), the peak torque tau_peak and that estimate
(estimated_error): these diagnostics of its integration have no counterpart here.</p>
<p>By default the spring rest angles follow x_c and r_y: both springs are unloaded at the
stroke centre (x_c, r_y), so x0 = x_c. The FMU's defaults are the same numbers for the default
x_c, r_y; after changing x_c or r_y, set theta4_rest and q4_rest explicitly to keep the
springs of the default design.</p>
</html>"));
end ZeroDynamics;
