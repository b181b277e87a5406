within SynergisticDesign;
partial block OrbitalStabilizerInterface "Interface of the orbital stabilizer (paper sec. 4): zeta = (I, e, edot) driven to 0 by a periodic LQR"
  extends SynergisticDesign.Interfaces.PartialMechanismParameters;
  parameter SI.Position r_y(min = -10, max = 10) = 0.175 "Height of the virtual constraint y = r_y";
  parameter SI.Position x_start(min = -10, max = 10) = -0.0235 "Orbit start x = r_x(t*) at zero velocity: the target orbit is the zero-dynamics orbit through (x_start, 0)";
  parameter Real Qc_I(min = 0, max = 1e12) = 100 "Riccati weight Qc on the transverse coordinate I (Shiriaev's integral)" annotation(Dialog(group = "Controller"));
  parameter Real Qc_e(min = 0, max = 1e12) = 500 "Riccati weight Qc on the tracking error e = y - r_y" annotation(Dialog(group = "Controller"));
  parameter Real Qc_edot(min = 0, max = 1e12) = 100 "Riccati weight Qc on edot = ydot" annotation(Dialog(group = "Controller"));
  parameter Real Rc(min = 1e-12, max = 1e12) = 1 "Riccati weight Rc on the input v" annotation(Dialog(group = "Controller"));
  parameter SI.Time delay_compensation(min = 0, max = 0.1) = 0 "Evaluate the law at the state predicted this far ahead (u held); half the communication step offsets the delay of a zero-order hold; 0 = off" annotation(Dialog(group = "Controller"));
  parameter Real riccati_tolerance(min = 1e-14, max = 1e-2) = 1e-9 "Backward Riccati passes stop when max|P(0) - P(T_q)| <= this times max|P(0)|" annotation(Dialog(tab = "Advanced"));
  parameter Real max_passes(min = 1, max = 1000) = 50 "At most this many backward Riccati passes (a count; Real as in the FMU)" annotation(Dialog(tab = "Advanced"));
  input SI.Position x(start = -0.0235, min = -10, max = 10) "Plant end-effector position x";
  input SI.Position y(start = 0.175, min = -10, max = 10) "Plant end-effector position y";
  input SI.Velocity xdot(start = 0, min = -1e3, max = 1e3) "Plant end-effector velocity x";
  input SI.Velocity ydot(start = 0, min = -1e3, max = 1e3) "Plant end-effector velocity y";
  output SI.Torque u "Torque on joint 1: tau_0 + tau_v v";
  output SI.Position e "Tracking error e = y - r_y";
  output SI.Velocity edot "edot = ydot";
  output Units.TransverseCoordinate I "Shiriaev's integral I(x, xdot) of the target orbit (0 on the orbit)";
  output Units.Dimensionless phase "Phase s / T_q in [0, 1) of the orbit point nearest to (x, xdot) in (x/Delta_1, xdot/Delta_2)";
  output Units.Dimensionless dist "Normalized distance d((x, xdot), Gamma_x) of the paper";
  output SI.Time T_q "Period of the target orbit";
  annotation(Documentation(info = "<html>
<p>The law, for the design p = (k_b, k_t, delta_b, delta_t) and the T_q-periodic orbit
(xbar(t), xbardot(t)) of the zero dynamics started at (x_start, 0):</p>
<pre>
  u = tau_0(x, xdot, y, ydot) + tau_v(x, y) v        (input-output linearisation,
                                                      tau_0 = -f_y/g_y, tau_v = 1/g_y)
  e = y - r_y,  edot = ydot,
  I = xdot^2 - Psi(x_start, x) [0^2 - 2 int_{x_start}^x Psi(z, x_start) gamma/alpha dz]
      with Psi(a, b) = exp(-2 int_a^b beta/alpha dz)  (Shiriaev's integral, 0 on the orbit)
  v = -(1/Rc) (2 xdot g_v(x, e)/alpha(x), 0, 1) P(phase) zeta,   zeta = (I, e, edot),
</pre>
<p>where g_v = alpha g_x/g_y is the input factor of the transverse dynamics and P is the
T_q-periodic positive-definite solution of the Riccati equation
Pdot + A' P + P A + Qc = P B Rc^-1 B' P, Qc = diag(Qc_I, Qc_e, Qc_edot), with A(t), B(t) the
linearisation of the zeta dynamics along the orbit. The phase in [0, 1) indexes P: the orbit
point nearest to (x, xdot) in the normalised metric (x/Delta_1, xdot/Delta_2), Delta the ranges
of x and xdot on the orbit; dist is that normalised distance d((x, xdot), Gamma_x), the quantity
plotted in the paper's figures.</p>
<p>An implementation (the C FMU <code>OrbitalStabilizer</code>) precomputes the orbit, T_q and
P(t) from the parameters; it has the parameters, inputs and outputs declared here (plus
diagnostic outputs: the Riccati solution, the Floquet multipliers, the orbit's ranges). A block
that extends this interface must give the seven outputs.</p>
</html>"));
end OrbitalStabilizerInterface;
