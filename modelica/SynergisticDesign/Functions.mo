within SynergisticDesign;
package Functions "Closed-form kinematics and dynamics of the five-bar linkage (docs/case_study.md sec. 1-5)"
  extends SynergisticDesign.Icons.FunctionsPackage;

  function e "Unit vector (cos th, sin th)"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th "Angle";
    output Real v[2] "(cos th, sin th)";
  algorithm
    v := {cos(th), sin(th)};
    annotation(Inline = true, smoothOrder = 2, Documentation(info = "<html><p>Direction of a link at the absolute angle th. Part of the loop closure of <a href=\"modelica://SynergisticDesign.Mechanism\">Mechanism</a>, which the index reduction differentiates twice: it is inlined and smooth.</p></html>"));
  end e;

  function ePerp "e rotated by +90 deg: d e(th) / d th"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th "Angle";
    output Real v[2] "(-sin th, cos th)";
  algorithm
    v := {-sin(th), cos(th)};
    annotation(Inline = true, smoothOrder = 2, Documentation(info = "<html><p>Derivative of <a href=\"modelica://SynergisticDesign.Functions.e\">e</a> with respect to th; used in the constraint Jacobian.</p></html>"));
  end ePerp;

  function wrapAngle "Wrap an angle to (-pi, pi]"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle a "Angle";
    output SI.Angle w "a + 2 pi k in (-pi, pi]";
  algorithm
    w := atan2(sin(a), cos(a));
    annotation(Inline = true, Documentation(info = "<html><p>Smooth (dw/da = 1) except at a = pi + 2 pi k, where it jumps by 2 pi; no event is generated.</p></html>"));
  end wrapAngle;

  function inv2 "Inverse of a 2x2 matrix"
    extends SynergisticDesign.Icons.Function;
    input Real K[2, 2] "Matrix";
    output Real Ki[2, 2] "Inverse of K";
  protected
    Real det = K[1, 1]*K[2, 2] - K[1, 2]*K[2, 1] "Determinant";
  algorithm
    assert(abs(det) > 0, "inv2: singular 2x2 matrix (a dyad at its dead point, sin q = 0)");
    Ki := [K[2, 2], -K[1, 2]; -K[2, 1], K[1, 1]]/det;
  end inv2;

  function inertiaCoefficients "c[j,k] = sum_i m_i a_ij a_ik + delta_jk Jc_j of the open chain cut at B (docs/case_study.md sec. 4)"
    extends SynergisticDesign.Icons.Function;
    input SI.Length l[4] "Link lengths";
    input SI.Mass m[4] "Link masses";
    input SI.MomentOfInertia Jc[4] "Link inertias about their centres of mass (the midpoints)";
    output Real c[4, 4] "M_th[j,k] = c[j,k] cos(th_j - th_k) (kg.m2)";
  protected
    Real a[4, 4] "a[i,j]: lever of link j in the velocity of the centre of mass of link i (m)";
  algorithm
    for i in 1:4 loop
      for j in 1:4 loop
        a[i, j] := if j < i then l[j] else if j == i then l[i]/2 else 0;
      end for;
    end for;
    for j in 1:4 loop
      for k in 1:4 loop
        c[j, k] := sum(m[i]*a[i, j]*a[i, k] for i in 1:4) + (if j == k then Jc[j] else 0);
      end for;
    end for;
  end inertiaCoefficients;

  function massMatrixTheta "Mass matrix in absolute link angles: M_th[j,k] = c_jk cos(th_j - th_k)"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th[4] "Absolute link angles";
    input Real c[4, 4] "Inertia coefficients (kg.m2)";
    output Real M[4, 4] "Mass matrix (kg.m2)";
  algorithm
    for j in 1:4 loop
      for k in 1:4 loop
        M[j, k] := c[j, k]*cos(th[j] - th[k]);
      end for;
    end for;
  end massMatrixTheta;

  function velocityProductTheta "Centrifugal terms in absolute angles: (C_th thd)_j = sum_k c_jk sin(th_j - th_k) thd_k^2"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th[4] "Absolute link angles";
    input SI.AngularVelocity thd[4] "Absolute link angular velocities";
    input Real c[4, 4] "Inertia coefficients (kg.m2)";
    output SI.Torque h[4] "Velocity-product torques";
  algorithm
    for j in 1:4 loop
      h[j] := sum(c[j, k]*sin(th[j] - th[k])*thd[k]^2 for k in 1:4);
    end for;
  end velocityProductTheta;

  function springPotential "V = 1/2 k_b (th4 - theta4_rest)^2 + 1/2 k_t (q4 - q4_rest)^2 (docs/case_study.md sec. 3)"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th[4] "Absolute link angles";
    input SI.RotationalSpringConstant k_b "Bottom spring (th4)";
    input SI.RotationalSpringConstant k_t "Top spring (q4 = th4 - th3)";
    input SI.Angle theta4_rest "Rest angle of the bottom spring";
    input SI.Angle q4_rest "Rest angle of the top spring";
    output SI.Energy V "Spring energy";
  algorithm
    V := 0.5*k_b*wrapAngle(th[4] - theta4_rest)^2 + 0.5*k_t*wrapAngle(th[4] - th[3] - q4_rest)^2;
  end springPotential;

  function springGradientTheta "dV/dth: k_b on link 4 against the frame, k_t at joint E (q4 = th4 - th3)"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th[4] "Absolute link angles";
    input SI.RotationalSpringConstant k_b "Bottom spring (th4)";
    input SI.RotationalSpringConstant k_t "Top spring (q4 = th4 - th3)";
    input SI.Angle theta4_rest "Rest angle of the bottom spring";
    input SI.Angle q4_rest "Rest angle of the top spring";
    output SI.Torque g[4] "Spring torques dV/dth";
  protected
    SI.Torque tau_t "Torque of the top spring";
  algorithm
    tau_t := k_t*wrapAngle(th[4] - th[3] - q4_rest);
    g := {0, 0, -tau_t, k_b*wrapAngle(th[4] - theta4_rest) + tau_t};
  end springGradientTheta;

  function springHessianTheta "Constant Hessian of V in absolute angles"
    extends SynergisticDesign.Icons.Function;
    input SI.RotationalSpringConstant k_b "Bottom spring (th4)";
    input SI.RotationalSpringConstant k_t "Top spring (q4 = th4 - th3)";
    output Real H[4, 4] "d2V/dth2 (N.m/rad)";
  algorithm
    H := [0, 0, 0, 0; 0, 0, 0, 0; 0, 0, k_t, -k_t; 0, 0, -k_t, k_b + k_t];
  end springHessianTheta;

  function inverseKinematics "Absolute link angles th(chi) from the two dyads (docs/case_study.md sec. 1)"
    extends SynergisticDesign.Icons.Function;
    input SI.Position chi[2] "End-effector D = (x, y)";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    output SI.Angle th[4] "Absolute link angles";
  protected
    SI.Position d[2];
    SI.Length rho "Distance spanned by a dyad";
    Real cb "Cosine of the angle at the pivot (law of cosines)";
    SI.Position rC[2];
    SI.Position rE[2];
  algorithm
    // dyad 1 (A-C-D), '+' branch: the chain turns clockwise at C
    d := chi - rA;
    rho := sqrt(d*d);
    assert(rho > 0, "end-effector out of reach of links 1-2 (inverse kinematics of dyad A-C-D failed): (x, y) is the pivot A");
    cb := (l[1]^2 + rho^2 - l[2]^2)/(2*l[1]*rho);
    assert(abs(cb) < 1, "end-effector out of reach of links 1-2 (inverse kinematics of dyad A-C-D failed) at (x, y) = (" + String(chi[1]) + ", " + String(chi[2]) + ")");
    th[1] := atan2(d[2], d[1]) + acos(cb);
    rC := rA + l[1]*e(th[1]);
    th[2] := atan2(chi[2] - rC[2], chi[1] - rC[1]);
    // dyad 2 (B-E-D), '+' branch: the chain turns clockwise at D and E
    d := rB - chi;
    rho := sqrt(d*d);
    assert(rho > 0, "end-effector out of reach of links 3-4 (inverse kinematics of dyad B-E-D failed): (x, y) is the pivot B");
    cb := (l[3]^2 + rho^2 - l[4]^2)/(2*l[3]*rho);
    assert(abs(cb) < 1, "end-effector out of reach of links 3-4 (inverse kinematics of dyad B-E-D failed) at (x, y) = (" + String(chi[1]) + ", " + String(chi[2]) + ")");
    th[3] := atan2(d[2], d[1]) + acos(cb);
    rE := chi + l[3]*e(th[3]);
    th[4] := atan2(rB[2] - rE[2], rB[1] - rE[1]);
    annotation(Documentation(info = "<html><p>The two dyads on their '+' branches (the chain turns clockwise at C, D and E), as the C kernel. The argument of acos must be in (-1, 1): outside, the end-effector is out of reach of the two links of a dyad; at +-1 the dyad is stretched or folded. This is the C kernel's reachability test (<code>dyad_direction</code>); the function asserts it.</p></html>"));
  end inverseKinematics;

  function dyadSines "|sin q2| and |sin q4| from the distances |D - A| and |B - D|, negative where a dyad cannot reach"
    extends SynergisticDesign.Icons.Function;
    input SI.Position chi[2] "End-effector D = (x, y)";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    output Real sin_q2 "|sin q2| (dyad A-C-D); negative beyond reach";
    output Real sin_q4 "|sin q4| (dyad B-E-D); negative beyond reach";
  protected
    Real cq "cos of the relative angle (law of cosines)";
  algorithm
    cq := ((chi - rA)*(chi - rA) - l[1]^2 - l[2]^2)/(2*l[1]*l[2]);
    sin_q2 := if 1 - cq^2 >= 0 then sqrt(1 - cq^2) else -sqrt(cq^2 - 1);
    cq := ((rB - chi)*(rB - chi) - l[3]^2 - l[4]^2)/(2*l[3]*l[4]);
    sin_q4 := if 1 - cq^2 >= 0 then sqrt(1 - cq^2) else -sqrt(cq^2 - 1);
    annotation(Documentation(info = "<html><p>The margins of the domain N of the minimal form, as the C kernel's root functions (<code>mech_margins</code>): continuous in chi, positive inside, and |sin q| &ge; <a href=\"modelica://SynergisticDesign.Constants\">Constants.sinMin</a> is the condition the models assert.</p></html>"));
  end dyadSines;

  function jointAngles "q = S^-1 th, relative angles wrapped to (-pi, pi]"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th[4] "Absolute link angles";
    output SI.Angle q[4] "Joint angles: q1 absolute, q2..q4 relative";
  algorithm
    q := {th[1], wrapAngle(th[2] - th[1]), wrapAngle(th[3] - th[2]), wrapAngle(th[4] - th[3])};
  end jointAngles;

  function jacobianTheta "J_th = d th / d chi = [K1^-1; K2^-1] (docs/case_study.md sec. 1)"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th[4] "Absolute link angles";
    input SI.Length l[4] "Link lengths";
    output Real J[4, 2] "d th / d chi (rad/m)";
  protected
    Real K1[2, 2] "dD = K1 (dth1, dth2)";
    Real K2[2, 2] "dD = K2 (dth3, dth4)";
  algorithm
    K1 := transpose({l[1]*ePerp(th[1]), l[2]*ePerp(th[2])});
    K2 := -transpose({l[3]*ePerp(th[3]), l[4]*ePerp(th[4])});
    J[1:2, :] := inv2(K1);
    J[3:4, :] := inv2(K2);
  end jacobianTheta;

  function jacobianThetaDerivative "dJ_th[d]: derivative of J_th along the direction d of chi"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th[4] "Absolute link angles";
    input Real d[2] "Direction in chi";
    input SI.Length l[4] "Link lengths";
    output Real dJ[4, 2] "Directional derivative of J_th";
  protected
    Real J[4, 2];
    Real dth[4];
    Real K1i[2, 2];
    Real K2i[2, 2];
  algorithm
    J := jacobianTheta(th, l);
    dth := J*d;
    K1i := J[1:2, :];
    K2i := J[3:4, :];
    dJ[1:2, :] := K1i*transpose({l[1]*e(th[1])*dth[1], l[2]*e(th[2])*dth[2]})*K1i;
    dJ[3:4, :] := -K2i*transpose({l[3]*e(th[3])*dth[3], l[4]*e(th[4])*dth[4]})*K2i;
  end jacobianThetaDerivative;

  function velocityProductKinematics "omega_th in thdd = J_th chidd + omega_th (the two dyads differentiated twice)"
    extends SynergisticDesign.Icons.Function;
    input SI.Angle th[4] "Absolute link angles";
    input SI.AngularVelocity thd[4] "Absolute link angular velocities";
    input SI.Length l[4] "Link lengths";
    output SI.AngularAcceleration omega[4] "Velocity-product part of thdd";
  protected
    Real J[4, 2];
  algorithm
    J := jacobianTheta(th, l);
    omega[1:2] := J[1:2, :]*(l[1]*e(th[1])*thd[1]^2 + l[2]*e(th[2])*thd[2]^2);
    omega[3:4] := J[3:4, :]*(-l[3]*e(th[3])*thd[3]^2 - l[4]*e(th[4])*thd[4]^2);
  end velocityProductKinematics;

  function minimalForm "M_chi chidd + n_chi + G_chi = B_chi u at chi (paper eq. 5, docs/case_study.md sec. 4)"
    extends SynergisticDesign.Icons.Function;
    input SI.Position chi[2] "End-effector D = (x, y)";
    input SI.Velocity chid[2] "Its velocity";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    input Real c[4, 4] "Inertia coefficients (kg.m2)";
    input SI.RotationalSpringConstant k_b "Bottom spring (th4)";
    input SI.RotationalSpringConstant k_t "Top spring (q4)";
    input SI.Angle theta4_rest "Rest angle of the bottom spring";
    input SI.Angle q4_rest "Rest angle of the top spring";
    output Real M_chi[2, 2] "Mass matrix in chi (kg)";
    output Real n_chi[2] "C_chi(chi, chid) chid (N)";
    output Real G_chi[2] "Spring forces in chi (N)";
    output Real B_chi[2] "Input map grad_chi th1 (rad/m)";
  protected
    SI.Angle th[4];
    Real J[4, 2];
    SI.AngularVelocity thd[4];
    Real Mth[4, 4];
  algorithm
    th := inverseKinematics(chi, rA, rB, l);
    J := jacobianTheta(th, l);
    thd := J*chid;
    Mth := massMatrixTheta(th, c);
    M_chi := transpose(J)*Mth*J;
    n_chi := transpose(J)*(Mth*velocityProductKinematics(th, thd, l) + velocityProductTheta(th, thd, c));
    G_chi := transpose(J)*springGradientTheta(th, k_b, k_t, theta4_rest, q4_rest);
    B_chi := J[1, :];
  end minimalForm;

  function zeroDynamicsCoefficients "alpha, beta, gamma of alpha xdd + beta xd^2 + gamma = 0 on y = r_y (Bperp = (B2, -B1))"
    extends SynergisticDesign.Icons.Function;
    input SI.Position x "End-effector x";
    input SI.Position r_y "Height of the virtual constraint";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    input Real c[4, 4] "Inertia coefficients (kg.m2)";
    input SI.RotationalSpringConstant k_b "Bottom spring (th4)";
    input SI.RotationalSpringConstant k_t "Top spring (q4)";
    input SI.Angle theta4_rest "Rest angle of the bottom spring";
    input SI.Angle q4_rest "Rest angle of the top spring";
    output Real alpha "Coefficient of xdd";
    output Real beta "Coefficient of xd^2";
    output Real gamma "Spring term";
  protected
    Real M[2, 2];
    Real n[2];
    Real G[2];
    Real B[2];
    Real Bperp[2];
  algorithm
    // n_chi is quadratic in chid, so n_chi((x, r_y), (1, 0)) is the coefficient of xd^2
    (M, n, G, B) := minimalForm({x, r_y}, {1, 0}, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
    Bperp := {B[2], -B[1]};
    alpha := Bperp*M[:, 1];
    beta := Bperp*n;
    gamma := Bperp*G;
  end zeroDynamicsCoefficients;

  function zeroDynamicsTorque "tau_0 on the zero dynamics: the u that keeps y = r_y while x moves (docs/case_study.md sec. 5)"
    extends SynergisticDesign.Icons.Function;
    input SI.Position x "End-effector x";
    input SI.Velocity xdot "End-effector velocity in x";
    input SI.Position r_y "Height of the virtual constraint";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    input Real c[4, 4] "Inertia coefficients (kg.m2)";
    input SI.RotationalSpringConstant k_b "Bottom spring (th4)";
    input SI.RotationalSpringConstant k_t "Top spring (q4)";
    input SI.Angle theta4_rest "Rest angle of the bottom spring";
    input SI.Angle q4_rest "Rest angle of the top spring";
    output SI.Torque tau "Feedforward torque";
  protected
    Real M[2, 2];
    Real n[2];
    Real G[2];
    Real B[2];
    Real alpha;
  algorithm
    (M, n, G, B) := minimalForm({x, r_y}, {1, 0}, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
    n := xdot^2*n;
    alpha := B[2]*M[1, 1] - B[1]*M[2, 1];
    assert(abs(alpha) > 0, "alpha = 0 (g_y = 0): the input cannot act on y, at x = " + String(x));
    // both rows of M_chi (xdd, 0) + n + G = B u, with xdd eliminated
    tau := (M[1, 1]*(n[2] + G[2]) - M[2, 1]*(n[1] + G[1]))/alpha;
  end zeroDynamicsTorque;

  function gammaSlope "gamma(x) and its exact derivative gamma'(x) on y = r_y, with alpha(x)"
    extends SynergisticDesign.Icons.Function;
    input SI.Position x "End-effector x";
    input SI.Position r_y "Height of the virtual constraint";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    input Real c[4, 4] "Inertia coefficients (kg.m2)";
    input SI.RotationalSpringConstant k_b "Bottom spring (th4)";
    input SI.RotationalSpringConstant k_t "Top spring (q4)";
    input SI.Angle theta4_rest "Rest angle of the bottom spring";
    input SI.Angle q4_rest "Rest angle of the top spring";
    output Real gamma "Spring term of the zero dynamics";
    output Real dgamma "d gamma / dx";
    output Real alpha "Coefficient of xdd";
  protected
    SI.Angle th[4];
    Real J[4, 2];
    Real dJ[4, 2];
    SI.Torque gV[4];
    Real Bperp[2];
    Real dBperp[2] "B_chi = grad th1, so dB_chi/dx is row 1 of dJ_th[e1]";
    Real G[2];
    Real dG[2];
  algorithm
    th := inverseKinematics({x, r_y}, rA, rB, l);
    J := jacobianTheta(th, l);
    dJ := jacobianThetaDerivative(th, {1, 0}, l);
    gV := springGradientTheta(th, k_b, k_t, theta4_rest, q4_rest);
    Bperp := {J[1, 2], -J[1, 1]};
    dBperp := {dJ[1, 2], -dJ[1, 1]};
    G := transpose(J)*gV;
    // the springs' Hessian is constant in th
    dG := transpose(dJ)*gV + transpose(J)*springHessianTheta(k_b, k_t)*J[:, 1];
    gamma := Bperp*G;
    dgamma := dBperp*G + Bperp*dG;
    alpha := Bperp*(transpose(J)*massMatrixTheta(th, c)*J[:, 1]);
  end gammaSlope;

  function zeroDynamicsCentre "Equilibrium x0 of the zero dynamics (gamma(x0) = 0, Newton from x_guess) and Omega = d/dx(gamma/alpha) there"
    extends SynergisticDesign.Icons.Function;
    input SI.Position x_guess "Start of the Newton iteration: the stroke centre";
    input SI.Position r_y "Height of the virtual constraint";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    input Real c[4, 4] "Inertia coefficients (kg.m2)";
    input SI.RotationalSpringConstant k_b "Bottom spring (th4)";
    input SI.RotationalSpringConstant k_t "Top spring (q4)";
    input SI.Angle theta4_rest "Rest angle of the bottom spring";
    input SI.Angle q4_rest "Rest angle of the top spring";
    output SI.Position x0 "Equilibrium";
    output Units.SquaredFrequency Omega "gamma'(x0)/alpha(x0), since gamma(x0) = 0";
  protected
    Real gamma "gamma at x0";
    Real dgamma "gamma'(x0)";
    Real alpha "alpha at x0";
    Real beta "beta at x0";
    Real dx(unit = "m") "Last Newton step";
    Real sin_q2 "|sin q2| at x0";
    Real sin_q4 "|sin q4| at x0";
    Real margin "Smallest |sin q2|, |sin q4| over the iterates";
    Real alphaMin "Smallest |alpha| over the iterates";
  algorithm
    x0 := x_guess;
    dx := 1;
    margin := 1;
    alphaMin := 1;
    gamma := 0;
    dgamma := 0;
    alpha := 1;
    if k_b <= 0 and k_t <= 0 then
      // without springs every x is an equilibrium: x0 = x_guess, Omega = 0 (in the domain N)
      (sin_q2, sin_q4) := Functions.dyadSines({x0, r_y}, rA, rB, l);
      assert(sin_q2 >= Constants.sinMin and sin_q4 >= Constants.sinMin, "the stroke centre (x_c, r_y) = (" + String(x_guess) + ", " + String(r_y) + ") is outside the domain N of the zero dynamics: |sin q2| or |sin q4| < 0.02");
      (alpha, beta, gamma) := Functions.zeroDynamicsCoefficients(x0, r_y, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
      assert(abs(alpha) > 0, "alpha = 0 (g_y = 0) at the stroke centre x_c = " + String(x_guess));
      Omega := 0;
    else
      // Newton; the iteration stops at a step below newtonStep, where gamma' = 0, or at an
      // iterate outside N (asserted after the loop)
      for iteration in 1:Constants.newtonIterations loop
        if abs(dx) >= Constants.newtonStep and margin >= Constants.sinMin and alphaMin > 0 then
          (sin_q2, sin_q4) := Functions.dyadSines({x0, r_y}, rA, rB, l);
          margin := min(margin, min(sin_q2, sin_q4));
          if margin >= Constants.sinMin then
            (gamma, dgamma, alpha) := Functions.gammaSlope(x0, r_y, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
            alphaMin := min(alphaMin, abs(alpha));
            dx := if abs(dgamma) > 0 then gamma/dgamma else 0;
            x0 := x0 - dx;
          end if;
        end if;
      end for;
      assert(margin >= Constants.sinMin, "no equilibrium of the zero dynamics near the stroke centre x_c = " + String(x_guess) + ": the Newton iteration leaves the domain N (|sin q2| or |sin q4| < 0.02)");
      assert(alphaMin > 0, "no equilibrium of the zero dynamics near the stroke centre x_c = " + String(x_guess) + ": alpha = 0 (g_y = 0) on the Newton iteration");
      (sin_q2, sin_q4) := Functions.dyadSines({x0, r_y}, rA, rB, l);
      assert(sin_q2 >= Constants.sinMin and sin_q4 >= Constants.sinMin, "no equilibrium of the zero dynamics near the stroke centre x_c = " + String(x_guess) + ": Newton ends outside the domain N (|sin q2| or |sin q4| < 0.02)");
      (gamma, dgamma, alpha) := Functions.gammaSlope(x0, r_y, rA, rB, l, c, k_b, k_t, theta4_rest, q4_rest);
      assert(abs(gamma) <= Constants.equilibriumRelTol*abs(dgamma) + Constants.equilibriumAbsTol, "no equilibrium gamma(x0) = 0 of the zero dynamics near the stroke centre x_c = " + String(x_guess) + ": Newton did not converge");
      assert(abs(alpha) > 0, "alpha = 0 (g_y = 0) at the equilibrium of the zero dynamics near x_c = " + String(x_guess));
      Omega := dgamma/alpha;
    end if;
    annotation(Documentation(info = "<html>
<p>Newton's method on gamma from x_guess, as the C kernel's <code>mech_center</code>: at most
<a href=\"modelica://SynergisticDesign.Constants\">Constants.newtonIterations</a> steps, stopped
after a step below Constants.newtonStep or where gamma' = 0; every iterate must be in the domain N
(dyads reachable, |sin q2|, |sin q4| &ge; Constants.sinMin, alpha &ne; 0), and the result is
accepted only if |gamma(x0)| &le; Constants.equilibriumRelTol |gamma'(x0)| +
Constants.equilibriumAbsTol. Otherwise the function fails with an assert.</p>
<p>Without springs (k_b = k_t = 0) every x is an equilibrium: x0 = x_guess and Omega = 0.</p>
</html>"));
  end zeroDynamicsCentre;

  function bottomSpringRestAngle "theta4_rest that unloads the bottom spring at chi: th4(chi)"
    extends SynergisticDesign.Icons.Function;
    input SI.Position chi[2] "Point where the spring is unloaded";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    output SI.Angle theta4_rest "Absolute angle of link 4 at chi";
  protected
    SI.Angle th[4];
  algorithm
    th := inverseKinematics(chi, rA, rB, l);
    theta4_rest := th[4];
  end bottomSpringRestAngle;

  function topSpringRestAngle "q4_rest that unloads the top spring at chi: q4(chi)"
    extends SynergisticDesign.Icons.Function;
    input SI.Position chi[2] "Point where the spring is unloaded";
    input SI.Position rA[2] "Ground pivot A";
    input SI.Position rB[2] "Ground pivot B";
    input SI.Length l[4] "Link lengths";
    output SI.Angle q4_rest "Joint angle q4 at chi";
  protected
    SI.Angle th[4];
  algorithm
    th := inverseKinematics(chi, rA, rB, l);
    q4_rest := wrapAngle(th[4] - th[3]);
  end topSpringRestAngle;

  annotation(Documentation(info = "<html>
<p>Pure functions of the configuration and the parameters: the inverse kinematics of the two
dyads, the open chain's inertia cut at B, the two springs, the minimal form, its zero dynamics
and the equilibrium of the zero dynamics. The geometry enters as arrays (pivots rA, rB, lengths
l, inertia coefficients c), built once per model by
<a href=\"modelica://SynergisticDesign.Interfaces.PartialMechanismParameters\">PartialMechanismParameters</a>.</p>
<p>The functions assert where they cannot be evaluated (a point out of reach of a dyad, a singular
2x2 matrix, alpha = 0, a Newton iteration that does not converge); the margins of the domain N
(|sin q| &ge; Constants.sinMin) are asserted by the models along the trajectory.</p>
</html>"));
end Functions;
