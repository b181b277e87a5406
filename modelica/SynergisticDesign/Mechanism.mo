within SynergisticDesign;
model Mechanism "Five-bar linkage with two springs: the constrained equations of motion (paper eq. 1)"
  extends SynergisticDesign.Interfaces.PartialMechanism;
  extends SynergisticDesign.Icons.Linkage;
  import SynergisticDesign.Functions.e;
  import SynergisticDesign.Functions.ePerp;
protected
  final parameter SI.Angle th_guess[4] = Functions.inverseKinematics({x_start, y_start}, rA, rB, l) "Initial pose from the inverse kinematics: selects the assembly branch";
  final parameter Real S[4, 4] = [1, 0, 0, 0; 1, 1, 0, 0; 1, 1, 1, 0; 1, 1, 1, 1] "th = S q";
  final parameter Real b[4] = {1, 0, 0, 0} "Input map: u acts on q1";
  SI.Angle q[4](start = Functions.jointAngles(th_guess)) "Joint angles";
  SI.AngularVelocity qd[4](start = zeros(4)) "Joint velocities";
  SI.Angle th[4](start = th_guess) "Absolute link angles (their start selects the assembly branch)";
  SI.AngularVelocity thd[4] "Absolute link angular velocities";
  SI.Position rC[2] "Joint C (links 1-2)";
  SI.Position rD[2] "Joint D (links 2-3), the end-effector";
  SI.Position rE[2] "Joint E (links 3-4)";
  SI.Position rEnd[2] "End of link 4, closed on the pivot B";
  Real phi_q[2, 4] "Constraint Jacobian d phi / d q (m/rad)";
  Real Mth[4, 4] "Mass matrix of the open chain in absolute angles (kg.m2)";
  Real M[4, 4] "Mass matrix in q: S^T M_th S (kg.m2)";
  SI.Torque h[4] "Velocity-product term C(q, qd) qd";
  SI.Torque G[4] "Spring torques dV/dq";
  SI.Force lambda[2] "Lagrange multipliers: reaction force of the pivot B on link 4";
  SI.Energy T "Kinetic energy";
  SI.Energy V "Spring potential energy";
initial equation
  // the state is given in chi; the pose q follows from the loop closure
  x = x_start;
  y = y_start;
  xdot = xdot_start;
  ydot = ydot_start;
equation
  // kinematics of the open chain A-C-D-E-B
  th = S*q;
  thd = S*qd;
  der(q) = qd;
  rC = rA + l[1]*e(th[1]);
  rD = rC + l[2]*e(th[2]);
  rE = rD + l[3]*e(th[3]);
  rEnd = rE + l[4]*e(th[4]);
  // loop closure phi(q) = 0: link 4 ends on the ground pivot B
  rEnd = rB;
  phi_q = transpose({l[i]*ePerp(th[i]) for i in 1:4})*S;
  // energies: centres of mass at the link midpoints, T = 1/2 thd' M_th thd
  Mth = Functions.massMatrixTheta(th, c);
  T = 0.5*thd*Mth*thd;
  V = Functions.springPotential(th, k_b, k_t, theta4_rest, q4_rest);
  E = T + V;
  // equations of motion (paper eq. 1), the open-chain terms mapped to q by S
  M = transpose(S)*Mth*S;
  h = transpose(S)*Functions.velocityProductTheta(th, thd, c);
  G = transpose(S)*Functions.springGradientTheta(th, k_b, k_t, theta4_rest, q4_rest);
  M*der(qd) + h + G = b*u_applied + transpose(phi_q)*lambda;
  // outputs
  {x, y} = rD;
  {xdot, ydot} = der(rD);
  {q1, q2, q3, q4} = q;
  annotation(experiment(StartTime = 0, StopTime = 1, Interval = 1e-3, Tolerance = 1e-10), Documentation(info = "<html>
<p>The plant as the paper's index-3 DAE (eq. 1) in the four joint angles q = (q1, q2, q3, q4),
q1 the absolute crank angle and q2..q4 relative angles (th = S q the absolute link angles):</p>
<pre>
  M(q) qdd + C(q, qd) qd + G(q) = b u + phi_q(q)' lambda,   phi(q) = 0,
</pre>
<p>the loop closure phi as two position equations (link 4 ends on the pivot B) and lambda the
reaction force at B. No gravity, no damping; the springs act on th4 (k_b) and on q4 (k_t).</p>
<p>The tool reduces the index (it differentiates the loop closure twice: the functions
<a href=\"modelica://SynergisticDesign.Functions.e\">e</a> and
<a href=\"modelica://SynergisticDesign.Functions.ePerp\">ePerp</a> are inlined and smooth). The
state is given in chi = (x, y) of the end-effector; the start values of th (the inverse kinematics
of the start point) select the assembly branch, from th = 0 the solver would converge to the
mirrored dyad 2. The minimal form of the C FMU is not used here, so this model is an independent
check of it (<a href=\"modelica://SynergisticDesign.MechanismMinimalForm\">MechanismMinimalForm</a>
is that form).</p>
<p>The input u is a top-level input: to simulate, bind it
(<a href=\"modelica://SynergisticDesign.Examples.MechanismUnforced\">Examples.MechanismUnforced</a>,
<a href=\"modelica://SynergisticDesign.Examples.MechanismTestTorque\">Examples.MechanismTestTorque</a>).
The experiment is the FMU's default experiment.</p>
</html>"));
end Mechanism;
