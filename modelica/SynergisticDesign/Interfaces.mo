within SynergisticDesign;
package Interfaces "Partial classes: the parameters and the interface every model of the mechanism shares"
  extends SynergisticDesign.Icons.InterfacesPackage;

  partial model PartialMechanismParameters "The design, geometry and inertia of the five-bar linkage (the parameters every FMU shares)"
    parameter SI.RotationalSpringConstant k_b(min = 0, max = 1e3) = 0.1283 "Bottom spring: torsional stiffness between link 4 and the frame, on the absolute angle th4 at B";
    parameter SI.RotationalSpringConstant k_t(min = 0, max = 1e3) = 0 "Top spring: torsional stiffness between links 3 and 4, on the joint angle q4 at E";
    parameter SI.Length delta_b(min = 1e-4, max = 1) = 0.02 "Depth of link 4 (bottom); its mass and inertia scale with delta_b / delta_ref";
    parameter SI.Length delta_t(min = 1e-4, max = 1) = 0.02 "Depth of link 3 (top); its mass and inertia scale with delta_t / delta_ref";
    parameter SI.Position A_x(min = -10, max = 10) = -0.19 "Ground pivot A of the actuated link 1, x" annotation(Dialog(tab = "Geometry"));
    parameter SI.Position A_y(min = -10, max = 10) = 0.15 "Ground pivot A of the actuated link 1, y" annotation(Dialog(tab = "Geometry"));
    parameter SI.Position B_x(min = -10, max = 10) = 0 "Ground pivot B of link 4, x" annotation(Dialog(tab = "Geometry"));
    parameter SI.Position B_y(min = -10, max = 10) = 0 "Ground pivot B of link 4, y" annotation(Dialog(tab = "Geometry"));
    parameter SI.Length l_1(min = 1e-4, max = 10) = 0.080 "Length of link 1 (crank, A-C)" annotation(Dialog(tab = "Geometry"));
    parameter SI.Length l_2(min = 1e-4, max = 10) = 0.235 "Length of link 2 (coupler, C-D)" annotation(Dialog(tab = "Geometry"));
    parameter SI.Length l_3(min = 1e-4, max = 10) = 0.052 "Length of link 3 (top, D-E)" annotation(Dialog(tab = "Geometry"));
    parameter SI.Length l_4(min = 1e-4, max = 10) = 0.135 "Length of link 4 (bottom, E-B)" annotation(Dialog(tab = "Geometry"));
    parameter SI.Mass m_1(min = 0, max = 1e3) = 0.071 "Mass of link 1" annotation(Dialog(tab = "Inertia"));
    parameter SI.Mass m_2(min = 0, max = 1e3) = 0.195 "Mass of link 2" annotation(Dialog(tab = "Inertia"));
    parameter SI.Mass m_3_ref(min = 0, max = 1e3) = 0.049 "Mass of link 3 at depth delta_ref" annotation(Dialog(tab = "Inertia"));
    parameter SI.Mass m_4_ref(min = 0, max = 1e3) = 0.115 "Mass of link 4 at depth delta_ref" annotation(Dialog(tab = "Inertia"));
    parameter SI.MomentOfInertia Jc_1(min = 0, max = 1e2) = 0.188e-3 "Inertia of link 1 about its centre of mass (the midpoint)" annotation(Dialog(tab = "Inertia"));
    parameter SI.MomentOfInertia Jc_2(min = 0, max = 1e2) = 1.041e-3 "Inertia of link 2 about its centre of mass" annotation(Dialog(tab = "Inertia"));
    parameter SI.MomentOfInertia Jc_3_ref(min = 0, max = 1e2) = 0.035e-3 "Inertia of link 3 about its centre of mass at depth delta_ref" annotation(Dialog(tab = "Inertia"));
    parameter SI.MomentOfInertia Jc_4_ref(min = 0, max = 1e2) = 0.767e-3 "Inertia of link 4 about its centre of mass at depth delta_ref" annotation(Dialog(tab = "Inertia"));
    parameter SI.Length delta_ref(min = 1e-4, max = 1) = 0.02 "Depth at which m_3_ref, m_4_ref, Jc_3_ref, Jc_4_ref hold" annotation(Dialog(tab = "Inertia"));
    parameter SI.Angle theta4_rest(min = -6.283185307179586, max = 6.283185307179586) = Functions.bottomSpringRestAngle(Constants.chi_centre, {A_x, A_y}, {B_x, B_y}, {l_1, l_2, l_3, l_4}) "Rest angle of the bottom spring (absolute angle th4 of link 4; by default unloaded at the stroke centre)";
    parameter SI.Angle q4_rest(min = -6.283185307179586, max = 6.283185307179586) = Functions.topSpringRestAngle(Constants.chi_centre, {A_x, A_y}, {B_x, B_y}, {l_1, l_2, l_3, l_4}) "Rest angle of the top spring (joint angle q4 at E; by default unloaded at the stroke centre)";
  protected
    final parameter SI.Position rA[2] = {A_x, A_y} "Ground pivot A";
    final parameter SI.Position rB[2] = {B_x, B_y} "Ground pivot B";
    final parameter SI.Length l[4] = {l_1, l_2, l_3, l_4} "Link lengths";
    final parameter SI.Mass m[4] = {m_1, m_2, m_3_ref*delta_t/delta_ref, m_4_ref*delta_b/delta_ref} "Link masses (links 3 and 4 scaled by their depth)";
    final parameter SI.MomentOfInertia Jc[4] = {Jc_1, Jc_2, Jc_3_ref*delta_t/delta_ref, Jc_4_ref*delta_b/delta_ref} "Link inertias about their centres of mass (links 3 and 4 scaled by their depth)";
    final parameter Real c[4, 4] = Functions.inertiaCoefficients(l, m, Jc) "Inertia coefficients: M_th[j,k] = c[j,k] cos(th_j - th_k) (kg.m2)";
    annotation(Documentation(info = "<html>
<p>The parameters of the C FMUs' shared table (<code>fmus/mechanism/linkage_vars.h</code>): the
design p = (k_b, k_t, delta_b, delta_t), the pivots, lengths, masses and inertias of paper
Table 1 (links 3 and 4 given at the depth delta_ref and scaled linearly with their depth), and the
spring rest angles, with the FMUs' names, defaults, units and ranges.</p>
<p>The rest angles default to the pose of the stroke centre
<a href=\"modelica://SynergisticDesign.Constants\">Constants.chi_centre</a> = (x_c, r_y) of
docs/case_study.md sec. 6.1, computed from the geometry (so they follow a change of the geometry;
<a href=\"modelica://SynergisticDesign.ZeroDynamics\">ZeroDynamics</a> binds them to its own x_c
and r_y). With the default geometry they are the FMUs' defaults
theta4_rest = -1.7122506063179996 rad, q4_rest = -0.7929773792348672 rad.</p>
</html>"));
  end PartialMechanismParameters;

  partial model PartialMechanism "The interface of the plant: the parameters, the start state, the torque u and the FMU's outputs"
    extends SynergisticDesign.Interfaces.PartialMechanismParameters;
    parameter SI.Position x_start(min = -10, max = 10) = -0.0235 "Initial end-effector position x (joint D)";
    parameter SI.Position y_start(min = -10, max = 10) = 0.175 "Initial end-effector position y (joint D)";
    parameter SI.Velocity xdot_start(min = -100, max = 100) = 0 "Initial end-effector velocity x";
    parameter SI.Velocity ydot_start(min = -100, max = 100) = 0 "Initial end-effector velocity y";
    parameter SI.Torque u_max(min = 0, max = 1e4) = 0 "Actuator limit: the torque applied is u clipped to [-u_max, u_max]; 0 = no limit";
    input SI.Torque u(start = 0, min = -1e4, max = 1e4) "Torque on the actuated joint 1 at A";
    output SI.Position x "End-effector position x (joint D)";
    output SI.Position y "End-effector position y (joint D)";
    output SI.Velocity xdot "End-effector velocity x";
    output SI.Velocity ydot "End-effector velocity y";
    output SI.Angle q1 "Absolute angle of link 1 (actuated)";
    output SI.Angle q2 "Angle of link 2 relative to link 1";
    output SI.Angle q3 "Angle of link 3 relative to link 2";
    output SI.Angle q4 "Angle of link 4 relative to link 3";
    output SI.Energy E "Total mechanical energy: kinetic + spring (constant when u = 0)";
    output SI.Torque u_applied "Torque applied on joint 1: u clipped to [-u_max, u_max] (u when u_max = 0)";
    output SI.Time t_saturated(start = 0, fixed = true) "Time from the start during which |u| exceeded u_max > 0";
    output Units.InputEnergy u_energy(start = 0, fixed = true) "Integral of u_applied^2 from the start to t";
  protected
    final parameter SI.Torque u_limit = if u_max > 0 then u_max else 1e100 "The limit in force: u_max, or none (u_max = 0: beyond any u, |u| <= 1e4)";
    Real sin_q2 "|sin q2| of the dyad A-C-D (negative beyond reach)";
    Real sin_q4 "|sin q4| of the dyad B-E-D (negative beyond reach)";
  equation
    // the actuator limit (the FMU holds u over a communication step and sums exactly over
    // the steps; here u is continuous and the two are integrated)
    u_applied = noEvent(min(max(u, -u_limit), u_limit));
    der(t_saturated) = noEvent(if abs(u) > u_limit then 1 else 0);
    der(u_energy) = u_applied^2;
    (sin_q2, sin_q4) = Functions.dyadSines({x, y}, rA, rB, l);
    assert(sin_q2 >= Constants.sinMin, "(x, y) = (" + String(x) + ", " + String(y) + ") leaves the minimal-form domain N: dyad A-C-D near singular, |sin q2| < " + String(Constants.sinMin));
    assert(sin_q4 >= Constants.sinMin, "(x, y) = (" + String(x) + ", " + String(y) + ") leaves the minimal-form domain N: dyad B-E-D near singular, |sin q4| < " + String(Constants.sinMin));
    annotation(Documentation(info = "<html>
<p>The interface of the C FMU <code>Mechanism</code>: the shared parameters, the start state
(x_start, y_start, xdot_start, ydot_start) of the end-effector D, the actuator limit u_max, the
input u on joint 1 and the outputs x, y, xdot, ydot, q1..q4, E, u_applied, t_saturated,
u_energy.</p>
<p>The actuator limit: the torque on joint 1 is u_applied = u clipped to [-u_max, u_max] when
u_max &gt; 0 (u itself when u_max = 0, the default). t_saturated is the time during which |u|
exceeded u_max, u_energy the integral of u_applied^2, both from the start. The FMU holds u over
each communication step and sums both exactly over the steps; with a continuous u here they are
integrals, equal to the FMU's sums for a piecewise-constant u.</p>
<p>The state must stay in the domain N of the minimal form: both dyads reachable and
|sin q2|, |sin q4| &ge; <a href=\"modelica://SynergisticDesign.Constants\">Constants.sinMin</a>
= 0.02, asserted from the start on (the FMU's start check and root functions).</p>
</html>"));
  end PartialMechanism;

  annotation(Documentation(info = "<html><p>The partial classes that give the models the FMUs' interfaces.</p></html>"));
end Interfaces;
