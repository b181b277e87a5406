within SynergisticDesign;
model MechanismMinimalForm "Five-bar linkage with two springs in minimal coordinates chi = (x, y) (paper eq. 5), as the C FMU"
  extends SynergisticDesign.Interfaces.PartialMechanism(x(start = x_start, fixed = true), y(start = y_start, fixed = true), xdot(start = xdot_start, fixed = true), ydot(start = ydot_start, fixed = true));
  extends SynergisticDesign.Icons.Linkage;
protected
  Real M_chi[2, 2] "Mass matrix in chi: J' M_th J (kg)";
  SI.Force n_chi[2] "Velocity-product term C_chi chid";
  SI.Force G_chi[2] "Spring forces in chi";
  Real B_chi[2] "Input map in chi: grad th1 (rad/m)";
  SI.Angle th[4] "Absolute link angles from the inverse kinematics";
  SI.AngularVelocity thd[4] "Absolute link angular velocities";
equation
  der(x) = xdot;
  der(y) = ydot;
  (M_chi, n_chi, G_chi, B_chi) = Functions.minimalForm({x, y}, {xdot, ydot}, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
  M_chi*{der(xdot), der(ydot)} + n_chi + G_chi = B_chi*u_applied;
  th = Functions.inverseKinematics({x, y}, rA, rB, l);
  thd = Functions.jacobianTheta(th, l)*{xdot, ydot};
  {q1, q2, q3, q4} = Functions.jointAngles(th);
  E = 0.5*thd*Functions.massMatrixTheta(th, c)*thd + Functions.springPotential(th, k_b, k_t, theta4_rest, q4_rest);
  annotation(experiment(StartTime = 0, StopTime = 1, Interval = 1e-3, Tolerance = 1e-10), Documentation(info = "<html>
<p>The plant as an ODE in the end-effector coordinates chi = (x, y):</p>
<pre>
  M_chi(chi) chidd + n_chi(chi, chid) + G_chi(chi) = B_chi(chi) u,
</pre>
<p>with the inverse kinematics q(chi) explicit (<a href=\"modelica://SynergisticDesign.Functions.minimalForm\">Functions.minimalForm</a>).
This is the formulation of the C FMU <code>Mechanism</code>; simulated against
<a href=\"modelica://SynergisticDesign.Mechanism\">Mechanism</a> it checks the minimal form (which
<a href=\"modelica://SynergisticDesign.ZeroDynamics\">ZeroDynamics</a> is built on) against the
constrained equations of motion. It is valid in the domain N (both dyads reachable, |sin q2|,
|sin q4| &ge; 0.02), which the model asserts.</p>
<p>To simulate, bind u (<a href=\"modelica://SynergisticDesign.Examples.MechanismMinimalFormUnforced\">Examples.MechanismMinimalFormUnforced</a>,
<a href=\"modelica://SynergisticDesign.Examples.MechanismMinimalFormTestTorque\">Examples.MechanismMinimalFormTestTorque</a>).</p>
</html>"));
end MechanismMinimalForm;
