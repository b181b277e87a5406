within ;
package SynergisticDesign
  "Underactuated five-bar mechanism with springs: structure-control co-design (Tilli et al.)"
  /* Modelica sources of the case study, checked and simulated with rumoca
     (tests/test_modelica.py). The C FMUs in fmus/ implement the same models; names of
     parameters, inputs and outputs are the FMUs' names so the two can be cross-checked.

     Conventions (SPEC sec. 1): SI units, angles in rad and positive counter-clockwise,
     q = (q1, q2, q3, q4) with q1 the absolute crank angle and q2..q4 relative angles,
     th = S*q the absolute link angles (S lower-triangular ones), end-effector chi = D = (x, y).

     Formulation of Mechanism: the constrained equations of motion with Lagrange
     multipliers (paper eq. 1, index-3 DAE). rumoca 0.10.2 does the index reduction itself
     (it differentiates the loop closure twice and integrates four state coordinates), and
     the result agrees with the minimal form in chi (MechanismMinimalForm, the form of the
     C FMU) to 1e-11 m. The minimal-form functions (Functions.minimalForm) are also what
     ZeroDynamics is built on.

     Models with a top-level input cannot be simulated by rumoca: MechanismUnforced,
     MechanismTestTorque and MechanismMinimalFormTestTorque bind u in a component.

     The package is self-contained: it does not use the Modelica Standard Library (rumoca
     does not ship it), so the SI types below mirror Modelica.SIunits locally. */

  package SI "SI types with Modelica.SIunits-style unit strings (local: no MSL dependency)"
    type Angle = Real(final quantity = "Angle", final unit = "rad", displayUnit = "deg");
    type AngularVelocity = Real(final quantity = "AngularVelocity", final unit = "rad/s");
    type AngularAcceleration = Real(final quantity = "AngularAcceleration", final unit = "rad/s2");
    type Length = Real(final quantity = "Length", final unit = "m");
    type Position = Real(final quantity = "Length", final unit = "m");
    type Velocity = Real(final quantity = "Velocity", final unit = "m/s");
    type Acceleration = Real(final quantity = "Acceleration", final unit = "m/s2");
    type Mass = Real(final quantity = "Mass", final unit = "kg", min = 0);
    type MomentOfInertia = Real(final quantity = "MomentOfInertia", final unit = "kg.m2", min = 0);
    type Force = Real(final quantity = "Force", final unit = "N");
    type Torque = Real(final quantity = "Torque", final unit = "N.m");
    type RotationalSpringConstant = Real(final quantity = "RotationalSpringConstant",
      final unit = "N.m/rad", min = 0);
    type Energy = Real(final quantity = "Energy", final unit = "J");
    type Time = Real(final quantity = "Time", final unit = "s");
    type SquaredFrequency = Real(final quantity = "SquaredFrequency", final unit = "s-2")
      "Unit of Omega = d/dx(gamma/alpha)";
  end SI;

  package Data "Geometry and inertia of the case study (paper Table 1, SPEC sec. 1-3)"
    constant Real pi = 3.14159265358979323846;
    constant SI.Position rA[2] = {-0.19, 0.15} "Ground pivot A of the actuated crank (paper)";
    constant SI.Position rB[2] = {0.0, 0.0} "Second ground pivot B, the frame origin";
    constant SI.Length l[4] = {0.080, 0.235, 0.052, 0.135} "Link lengths l1..l4";
    constant SI.Mass m_ref[4] = {0.071, 0.195, 0.049, 0.115}
      "Link masses; m3, m4 at the reference depth delta_ref";
    constant SI.MomentOfInertia J_ref[4] = {0.188e-3, 1.041e-3, 0.035e-3, 0.767e-3}
      "Inertias about the link COM; J3, J4 at the reference depth delta_ref";
    constant SI.Length delta_ref = 0.02
      "Link depth of Table 1: links 3 and 4 scale linearly with their depth";
    constant SI.Position x_c = -0.0125 "Stroke centre (SPEC sec. 6)";
    constant SI.Position r_y = 0.175 "Height of the horizontal stroke (SPEC sec. 6)";
    constant SI.Angle theta4_rest = -1.7122506063179996
      "Rest angle of the kb spring: th4 at the stroke centre (x_c, r_y)";
    constant SI.Angle q4_rest = -0.7929773792348672
      "Rest angle of the kt spring: q4 at the stroke centre (x_c, r_y)";
  end Data;

  package Functions "Closed-form kinematics and dynamics (SPEC sec. 1-5)"
    function e "Unit vector (cos th, sin th)"
      input SI.Angle th;
      output Real v[2];
    algorithm
      v := {cos(th), sin(th)};
    end e;

    function ePerp "e rotated by +90 deg: d e(th)/d th"
      input SI.Angle th;
      output Real v[2];
    algorithm
      v := {-sin(th), cos(th)};
    end ePerp;

    function wrapAngle "Wrap an angle to (-pi, pi] (smooth except at +-pi, so no events)"
      input SI.Angle a;
      output SI.Angle w;
    algorithm
      w := atan2(sin(a), cos(a));
    end wrapAngle;

    function inv2 "Inverse of a 2x2 matrix"
      input Real K[2, 2];
      output Real Ki[2, 2];
    protected
      Real det;
    algorithm
      det := K[1, 1]*K[2, 2] - K[1, 2]*K[2, 1];
      Ki := [K[2, 2], -K[1, 2]; -K[2, 1], K[1, 1]]/det;
    end inv2;

    function linkMasses "Masses and COM inertias of links 1..4 (Table 1, scaled by depth)"
      input SI.Length delta_b "Depth of link 4 (bottom)";
      input SI.Length delta_t "Depth of link 3 (top)";
      output SI.Mass m[4];
      output SI.MomentOfInertia J[4];
    algorithm
      m := {Data.m_ref[1], Data.m_ref[2], Data.m_ref[3]*delta_t/Data.delta_ref,
        Data.m_ref[4]*delta_b/Data.delta_ref};
      J := {Data.J_ref[1], Data.J_ref[2], Data.J_ref[3]*delta_t/Data.delta_ref,
        Data.J_ref[4]*delta_b/Data.delta_ref};
    end linkMasses;

    function inertiaCoefficients
      "c[j,k] = sum_i m_i a_ij a_ik + delta_jk J_j of the open chain cut at B (SPEC sec. 4)"
      input SI.Length delta_b;
      input SI.Length delta_t;
      output Real c[4, 4] "M_th[j,k] = c[j,k] cos(th_j - th_k)";
    protected
      SI.Mass m[4];
      SI.MomentOfInertia J[4];
      Real a[4, 4] "a[i,j]: lever of link j in the COM velocity of link i";
    algorithm
      (m, J) := linkMasses(delta_b, delta_t);
      for i in 1:4 loop
        for j in 1:4 loop
          // COMs at the link midpoints: full length of the links before i, half of link i
          a[i, j] := if j < i then Data.l[j] else if j == i then Data.l[i]/2 else 0;
        end for;
      end for;
      for j in 1:4 loop
        for k in 1:4 loop
          c[j, k] := sum(m[i]*a[i, j]*a[i, k] for i in 1:4) + (if j == k then J[j] else 0);
        end for;
      end for;
    end inertiaCoefficients;

    function massMatrixTheta
      "Mass matrix in absolute link angles: M_th[j,k] = c_jk cos(th_j - th_k)"
      input SI.Angle th[4];
      input Real c[4, 4];
      output Real M[4, 4];
    algorithm
      for j in 1:4 loop
        for k in 1:4 loop
          M[j, k] := c[j, k]*cos(th[j] - th[k]);
        end for;
      end for;
    end massMatrixTheta;

    function velocityProductTheta
      "Centrifugal terms in absolute angles: (C_th thd)_j = sum_k c_jk sin(th_j - th_k) thd_k^2"
      input SI.Angle th[4];
      input SI.AngularVelocity thd[4];
      input Real c[4, 4];
      output Real h[4];
    algorithm
      for j in 1:4 loop
        h[j] := sum(c[j, k]*sin(th[j] - th[k])*thd[k]^2 for k in 1:4);
      end for;
    end velocityProductTheta;

    function springPotential
      "V = 1/2 kb (th4 - theta4_rest)^2 + 1/2 kt (q4 - q4_rest)^2 (SPEC sec. 3)"
      input SI.Angle th[4];
      input SI.RotationalSpringConstant k_b;
      input SI.RotationalSpringConstant k_t;
      input SI.Angle theta4_rest;
      input SI.Angle q4_rest;
      output SI.Energy V;
    algorithm
      V := 0.5*k_b*wrapAngle(th[4] - theta4_rest)^2 + 0.5*k_t*wrapAngle(th[4] - th[3] - q4_rest)^2;
    end springPotential;

    function springGradientTheta
      "dV/dth: kb on link 4 against ground, kt at joint E (q4 = th4 - th3)"
      input SI.Angle th[4];
      input SI.RotationalSpringConstant k_b;
      input SI.RotationalSpringConstant k_t;
      input SI.Angle theta4_rest;
      input SI.Angle q4_rest;
      output SI.Torque g[4];
    protected
      SI.Torque tau_t "Torque of the top spring";
    algorithm
      tau_t := k_t*wrapAngle(th[4] - th[3] - q4_rest);
      g := {0, 0, -tau_t, k_b*wrapAngle(th[4] - theta4_rest) + tau_t};
    end springGradientTheta;

    function springHessianTheta "Constant Hessian of V in absolute angles"
      input SI.RotationalSpringConstant k_b;
      input SI.RotationalSpringConstant k_t;
      output Real H[4, 4];
    algorithm
      H := [0, 0, 0, 0; 0, 0, 0, 0; 0, 0, k_t, -k_t; 0, 0, -k_t, k_b + k_t];
    end springHessianTheta;

    function inverseKinematics "Absolute link angles th(chi) from the two dyads (SPEC sec. 1)"
      input SI.Position chi[2] "End-effector D = (x, y)";
      output SI.Angle th[4];
    protected
      Real d[2];
      Real rho;
      SI.Position rC[2];
      SI.Position rE[2];
    algorithm
      // Dyad 1 (A-C-D), '+' branch: the chain turns clockwise at C
      d := chi - Data.rA;
      rho := sqrt(d*d);
      th[1] := atan2(d[2], d[1])
        + acos((Data.l[1]^2 + rho^2 - Data.l[2]^2)/(2*Data.l[1]*rho));
      rC := Data.rA + Data.l[1]*e(th[1]);
      th[2] := atan2(chi[2] - rC[2], chi[1] - rC[1]);
      // Dyad 2 (B-E-D), '+' branch: the chain turns clockwise at D and E
      d := Data.rB - chi;
      rho := sqrt(d*d);
      th[3] := atan2(d[2], d[1])
        + acos((Data.l[3]^2 + rho^2 - Data.l[4]^2)/(2*Data.l[3]*rho));
      rE := chi + Data.l[3]*e(th[3]);
      th[4] := atan2(Data.rB[2] - rE[2], Data.rB[1] - rE[1]);
    end inverseKinematics;

    function jointAngles "q = S^-1 th, relative angles wrapped to (-pi, pi]"
      input SI.Angle th[4];
      output SI.Angle q[4];
    algorithm
      q := {th[1], wrapAngle(th[2] - th[1]), wrapAngle(th[3] - th[2]), wrapAngle(th[4] - th[3])};
    end jointAngles;

    function jacobianTheta "J_th = d th / d chi = [K1^-1; K2^-1] (SPEC sec. 1)"
      input SI.Angle th[4];
      output Real J[4, 2];
    protected
      Real K1[2, 2] "dD = K1 (dth1, dth2)";
      Real K2[2, 2] "dD = K2 (dth3, dth4)";
    algorithm
      K1 := transpose({Data.l[1]*ePerp(th[1]), Data.l[2]*ePerp(th[2])});
      K2 := -transpose({Data.l[3]*ePerp(th[3]), Data.l[4]*ePerp(th[4])});
      J[1:2, :] := inv2(K1);
      J[3:4, :] := inv2(K2);
    end jacobianTheta;

    function jacobianThetaDerivative "dJ_th[d]: derivative of J_th along the direction d of chi"
      input SI.Angle th[4];
      input Real d[2];
      output Real dJ[4, 2];
    protected
      Real J[4, 2];
      Real dth[4];
      Real K1i[2, 2];
      Real K2i[2, 2];
    algorithm
      J := jacobianTheta(th);
      dth := J*d;
      K1i := J[1:2, :];
      K2i := J[3:4, :];
      dJ[1:2, :] := K1i*transpose({Data.l[1]*e(th[1])*dth[1], Data.l[2]*e(th[2])*dth[2]})*K1i;
      dJ[3:4, :] := -K2i*transpose({Data.l[3]*e(th[3])*dth[3], Data.l[4]*e(th[4])*dth[4]})*K2i;
    end jacobianThetaDerivative;

    function velocityProductKinematics
      "omega_th in thdd = J_th chidd + omega_th (from differentiating the two dyads twice)"
      input SI.Angle th[4];
      input SI.AngularVelocity thd[4];
      output Real omega[4];
    protected
      Real J[4, 2];
    algorithm
      J := jacobianTheta(th);
      omega[1:2] := J[1:2, :]*(Data.l[1]*e(th[1])*thd[1]^2 + Data.l[2]*e(th[2])*thd[2]^2);
      omega[3:4] := J[3:4, :]*(-Data.l[3]*e(th[3])*thd[3]^2 - Data.l[4]*e(th[4])*thd[4]^2);
    end velocityProductKinematics;

    function minimalForm
      "M_chi chidd + n_chi + G_chi = B_chi u at chi (paper eq. 5, SPEC sec. 4)"
      input SI.Position chi[2];
      input SI.Velocity chid[2];
      input SI.RotationalSpringConstant k_b;
      input SI.RotationalSpringConstant k_t;
      input SI.Length delta_b;
      input SI.Length delta_t;
      input SI.Angle theta4_rest;
      input SI.Angle q4_rest;
      output Real M_chi[2, 2];
      output Real n_chi[2] "C_chi(chi, chid) chid";
      output Real G_chi[2];
      output Real B_chi[2] "grad_chi th1";
    protected
      SI.Angle th[4];
      Real J[4, 2];
      SI.AngularVelocity thd[4];
      Real c[4, 4];
      Real Mth[4, 4];
    algorithm
      th := inverseKinematics(chi);
      J := jacobianTheta(th);
      thd := J*chid;
      c := inertiaCoefficients(delta_b, delta_t);
      Mth := massMatrixTheta(th, c);
      M_chi := transpose(J)*Mth*J;
      n_chi := transpose(J)*(Mth*velocityProductKinematics(th, thd)
        + velocityProductTheta(th, thd, c));
      G_chi := transpose(J)*springGradientTheta(th, k_b, k_t, theta4_rest, q4_rest);
      B_chi := J[1, :];
    end minimalForm;

    function zeroDynamicsCoefficients
      "alpha, beta, gamma of alpha xdd + beta xd^2 + gamma = 0 on y = r_y (Bperp = (B2, -B1))"
      input SI.Position x;
      input SI.Position r_y;
      input SI.RotationalSpringConstant k_b;
      input SI.RotationalSpringConstant k_t;
      input SI.Length delta_b;
      input SI.Length delta_t;
      input SI.Angle theta4_rest;
      input SI.Angle q4_rest;
      output Real alpha;
      output Real beta;
      output Real gamma;
    protected
      Real M[2, 2];
      Real n[2];
      Real G[2];
      Real B[2];
      Real Bperp[2];
    algorithm
      // n_chi is quadratic in chid, so n_chi((x, r_y), (1, 0)) is the coefficient of xd^2
      (M, n, G, B) := minimalForm({x, r_y}, {1, 0}, k_b, k_t, delta_b, delta_t, theta4_rest,
        q4_rest);
      Bperp := {B[2], -B[1]};
      alpha := Bperp*M[:, 1];
      beta := Bperp*n;
      gamma := Bperp*G;
    end zeroDynamicsCoefficients;

    function zeroDynamicsTorque
      "tau_0 on the zero dynamics: u that keeps y = r_y while x moves (SPEC sec. 5)"
      input SI.Position x;
      input SI.Velocity xdot;
      input SI.Position r_y;
      input SI.RotationalSpringConstant k_b;
      input SI.RotationalSpringConstant k_t;
      input SI.Length delta_b;
      input SI.Length delta_t;
      input SI.Angle theta4_rest;
      input SI.Angle q4_rest;
      output SI.Torque tau;
    protected
      Real M[2, 2];
      Real n[2];
      Real G[2];
      Real B[2];
      Real alpha;
    algorithm
      (M, n, G, B) := minimalForm({x, r_y}, {1, 0}, k_b, k_t, delta_b, delta_t, theta4_rest,
        q4_rest);
      n := xdot^2*n;
      alpha := B[2]*M[1, 1] - B[1]*M[2, 1];
      // both rows of M_chi (xdd, 0) + n + G = B u, with xdd eliminated
      tau := (M[1, 1]*(n[2] + G[2]) - M[2, 1]*(n[1] + G[1]))/alpha;
    end zeroDynamicsTorque;

    function gammaSlope "gamma(x) and its exact derivative gamma'(x) on y = r_y, with alpha(x)"
      input SI.Position x;
      input SI.Position r_y;
      input SI.RotationalSpringConstant k_b;
      input SI.RotationalSpringConstant k_t;
      input SI.Length delta_b;
      input SI.Length delta_t;
      input SI.Angle theta4_rest;
      input SI.Angle q4_rest;
      output Real gamma;
      output Real dgamma "d gamma / dx";
      output Real alpha;
    protected
      SI.Angle th[4];
      Real J[4, 2];
      Real dJ[4, 2] "dJ_th[e1]";
      Real gV[4] "dV/dth";
      Real Bperp[2];
      Real dBperp[2];
      Real G[2];
      Real dG[2];
      Real Mth[4, 4];
    algorithm
      th := inverseKinematics({x, r_y});
      J := jacobianTheta(th);
      dJ := jacobianThetaDerivative(th, {1, 0});
      gV := springGradientTheta(th, k_b, k_t, theta4_rest, q4_rest);
      Bperp := {J[1, 2], -J[1, 1]};
      dBperp := {dJ[1, 2], -dJ[1, 1]} "B_chi = grad th1, so dB_chi/dx is row 1 of dJ_th[e1]";
      G := transpose(J)*gV;
      // the springs' Hessian is constant in th
      dG := transpose(dJ)*gV + transpose(J)*springHessianTheta(k_b, k_t)*J[:, 1];
      gamma := Bperp*G;
      dgamma := dBperp*G + Bperp*dG;
      Mth := massMatrixTheta(th, inertiaCoefficients(delta_b, delta_t));
      alpha := Bperp*(transpose(J)*Mth*J[:, 1]);
    end gammaSlope;

    function zeroDynamicsCentre
      "Equilibrium x0 (gamma(x0) = 0, Newton from x_guess) and Omega = d/dx(gamma/alpha) there"
      input SI.Position x_guess "Start of the Newton iteration: the stroke centre";
      input SI.Position r_y;
      input SI.RotationalSpringConstant k_b;
      input SI.RotationalSpringConstant k_t;
      input SI.Length delta_b;
      input SI.Length delta_t;
      input SI.Angle theta4_rest;
      input SI.Angle q4_rest;
      output SI.Position x0;
      output SI.SquaredFrequency Omega "gamma'(x0)/alpha(x0), since gamma(x0) = 0";
    protected
      Real gamma;
      Real dgamma;
      Real alpha;
    algorithm
      x0 := x_guess;
      (gamma, dgamma, alpha) := gammaSlope(x0, r_y, k_b, k_t, delta_b, delta_t, theta4_rest,
        q4_rest);
      // without springs every x is an equilibrium and Omega = 0: keep x0 = x_guess
      for iteration in 1:30 loop
        if dgamma <> 0 and abs(gamma) > 1e-15*abs(dgamma) then
          x0 := x0 - gamma/dgamma;
          (gamma, dgamma, alpha) := gammaSlope(x0, r_y, k_b, k_t, delta_b, delta_t,
            theta4_rest, q4_rest);
        end if;
      end for;
      Omega := dgamma/alpha;
    end zeroDynamicsCentre;
  end Functions;

  model Mechanism "Five-bar mechanism with two springs: constrained equations of motion"
    /* Choice of formulation: rumoca 0.10.2 reduces the index of this DAE by itself (the
       loop closure is differentiated twice, four state coordinates are integrated), so the
       model is written as the paper's index-3 DAE (eq. 1)
         M(q) qdd + C(q, qd) qd + G(q) = b u + phi_q(q)^T lambda,   phi(q) = 0
       in the four joint angles, with the loop closure as two position equations and lambda
       the reaction force at the pivot B. The minimal form in chi = (x, y) is not used here:
       it is in Functions.minimalForm (ZeroDynamics, MechanismMinimalForm) and in the C FMU,
       so this model is an independent check of it.
       Initialisation: the state is given in chi. rumoca solves the loop closure for the
       absolute angles th, and their start values (the inverse kinematics of the start point)
       select the assembly branch; from th = 0 it would converge to the mirrored dyad 2. */
    import SynergisticDesign.Functions.e;
    import SynergisticDesign.Functions.ePerp;

    parameter SI.RotationalSpringConstant k_b = 0.1283
      "Stiffness of the bottom spring (link 4 to ground)";
    parameter SI.RotationalSpringConstant k_t = 0
      "Stiffness of the top spring (joint E, links 3-4)";
    parameter SI.Length delta_b = 0.02 "Depth of link 4 (bottom)";
    parameter SI.Length delta_t = 0.02 "Depth of link 3 (top)";
    parameter SI.Position x_start = -0.0235 "Initial end-effector x";
    parameter SI.Position y_start = 0.175 "Initial end-effector y";
    parameter SI.Velocity xdot_start = 0 "Initial end-effector velocity in x";
    parameter SI.Velocity ydot_start = 0 "Initial end-effector velocity in y";
    parameter SI.Angle theta4_rest = Data.theta4_rest
      "Rest angle of the k_b spring (th4 at the stroke centre)";
    parameter SI.Angle q4_rest = Data.q4_rest
      "Rest angle of the k_t spring (q4 at the stroke centre)";

    input SI.Torque u "Torque on the crank (joint A, q1)";
    output SI.Position x "End-effector (joint D) x";
    output SI.Position y "End-effector (joint D) y";
    output SI.Velocity xdot "End-effector velocity in x";
    output SI.Velocity ydot "End-effector velocity in y";
    output SI.Angle q1 "Absolute crank angle";
    output SI.Angle q2 "Angle of link 2 relative to link 1";
    output SI.Angle q3 "Angle of link 3 relative to link 2";
    output SI.Angle q4 "Angle of link 4 relative to link 3";
    output SI.Energy E "Total energy T + V (constant when u = 0)";

  protected
    final parameter Real c[4, 4] = Functions.inertiaCoefficients(delta_b, delta_t)
      "Inertia coefficients of M_th";
    final parameter SI.Angle th_guess[4] = Functions.inverseKinematics({x_start, y_start})
      "Initial pose from the inverse kinematics: selects the assembly branch";
    final parameter Real S[4, 4] = [1, 0, 0, 0; 1, 1, 0, 0; 1, 1, 1, 0; 1, 1, 1, 1]
      "th = S q";
    final parameter Real b[4] = {1, 0, 0, 0} "Input map: u acts on q1";
    SI.Angle q[4](start = Functions.jointAngles(th_guess)) "Joint angles";
    SI.AngularVelocity qd[4](start = zeros(4)) "Joint velocities";
    SI.Angle th[4](start = th_guess)
      "Absolute link angles (their start selects the assembly branch, see above)";
    SI.AngularVelocity thd[4] "Absolute link angular velocities";
    SI.Position rC[2] "Joint C (links 1-2)";
    SI.Position rD[2] "Joint D (links 2-3), the end-effector";
    SI.Position rE[2] "Joint E (links 3-4)";
    SI.Position rB[2] "End of link 4, closed on the pivot B";
    Real phi_q[2, 4] "Constraint Jacobian d phi / d q";
    Real Mth[4, 4] "Mass matrix of the open chain in absolute angles";
    Real M[4, 4] "Mass matrix in q: S^T M_th S";
    Real h[4] "Velocity-product term C(q, qd) qd";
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
    rC = Data.rA + Data.l[1]*e(th[1]);
    rD = rC + Data.l[2]*e(th[2]);
    rE = rD + Data.l[3]*e(th[3]);
    rB = rE + Data.l[4]*e(th[4]);
    // loop closure phi(q) = 0: link 4 ends on the ground pivot B
    rB = Data.rB;
    phi_q = transpose({Data.l[i]*ePerp(th[i]) for i in 1:4})*S;

    // energies: COMs at the link midpoints, T = 1/2 thd' M_th thd
    Mth = Functions.massMatrixTheta(th, c);
    T = 0.5*thd*Mth*thd;
    V = Functions.springPotential(th, k_b, k_t, theta4_rest, q4_rest);
    E = T + V;

    // equations of motion (paper eq. 1), the open-chain terms mapped to q by S
    M = transpose(S)*Mth*S;
    h = transpose(S)*Functions.velocityProductTheta(th, thd, c);
    G = transpose(S)*Functions.springGradientTheta(th, k_b, k_t, theta4_rest, q4_rest);
    M*der(qd) + h + G = b*u + transpose(phi_q)*lambda;

    // outputs
    {x, y} = rD;
    {xdot, ydot} = der(rD);
    {q1, q2, q3, q4} = q;
  end Mechanism;

  model MechanismMinimalForm
    "Same mechanism in minimal coordinates chi = (x, y) (paper eq. 5): a cross-check of Mechanism"
    /* M_chi chidd + n_chi + G_chi = B_chi u with the inverse kinematics q(chi) explicit, as in
       the C FMU. Simulating it against Mechanism checks the minimal form (used by
       ZeroDynamics) against the constrained equations of motion. */
    parameter SI.RotationalSpringConstant k_b = 0.1283
      "Stiffness of the bottom spring (link 4 to ground)";
    parameter SI.RotationalSpringConstant k_t = 0
      "Stiffness of the top spring (joint E, links 3-4)";
    parameter SI.Length delta_b = 0.02 "Depth of link 4 (bottom)";
    parameter SI.Length delta_t = 0.02 "Depth of link 3 (top)";
    parameter SI.Position x_start = -0.0235 "Initial end-effector x";
    parameter SI.Position y_start = 0.175 "Initial end-effector y";
    parameter SI.Velocity xdot_start = 0 "Initial end-effector velocity in x";
    parameter SI.Velocity ydot_start = 0 "Initial end-effector velocity in y";
    parameter SI.Angle theta4_rest = Data.theta4_rest
      "Rest angle of the k_b spring (th4 at the stroke centre)";
    parameter SI.Angle q4_rest = Data.q4_rest
      "Rest angle of the k_t spring (q4 at the stroke centre)";

    input SI.Torque u "Torque on the crank (joint A, q1)";
    output SI.Position x(start = x_start, fixed = true) "End-effector (joint D) x";
    output SI.Position y(start = y_start, fixed = true) "End-effector (joint D) y";
    output SI.Velocity xdot(start = xdot_start, fixed = true) "End-effector velocity in x";
    output SI.Velocity ydot(start = ydot_start, fixed = true) "End-effector velocity in y";
    output SI.Angle q1 "Absolute crank angle";
    output SI.Angle q2 "Angle of link 2 relative to link 1";
    output SI.Angle q3 "Angle of link 3 relative to link 2";
    output SI.Angle q4 "Angle of link 4 relative to link 3";
    output SI.Energy E "Total energy T + V (constant when u = 0)";

  protected
    Real M_chi[2, 2] "Mass matrix in chi: J^T M J";
    Real n_chi[2] "Velocity-product term C_chi chid";
    Real G_chi[2] "Spring forces in chi";
    Real B_chi[2] "Input map in chi: grad th1";
    SI.Angle th[4] "Absolute link angles from the inverse kinematics";
    SI.AngularVelocity thd[4] "Absolute link angular velocities";

  equation
    der(x) = xdot;
    der(y) = ydot;
    (M_chi, n_chi, G_chi, B_chi) = Functions.minimalForm({x, y}, {xdot, ydot}, k_b, k_t,
      delta_b, delta_t, theta4_rest, q4_rest);
    M_chi*{der(xdot), der(ydot)} + n_chi + G_chi = B_chi*u;

    th = Functions.inverseKinematics({x, y});
    thd = Functions.jacobianTheta(th)*{xdot, ydot};
    {q1, q2, q3, q4} = Functions.jointAngles(th);
    E = 0.5*thd*Functions.massMatrixTheta(th, Functions.inertiaCoefficients(delta_b, delta_t))*thd
      + Functions.springPotential(th, k_b, k_t, theta4_rest, q4_rest);
  end MechanismMinimalForm;

  model ZeroDynamics
    "Zero dynamics on y = r_y, alpha(x) xdd + beta(x) xd^2 + gamma(x) = 0, and the costs J1, J2"
    /* SPEC sec. 5-6. The virtual holonomic constraint y = r_y is kept by the feedforward
       torque tau = tau_0(x, xd, r_y, 0); x starts at rest at the left end of the reference,
       r_x(0) = x_c + amplitude. Simulate over [0, T_r]: J1 and J2 at t = T_r are the
       design costs (paper eqs. 13-14). */
    parameter SI.RotationalSpringConstant k_b = 0.1283
      "Stiffness of the bottom spring (link 4 to ground)";
    parameter SI.RotationalSpringConstant k_t = 0
      "Stiffness of the top spring (joint E, links 3-4)";
    parameter SI.Length delta_b = 0.02 "Depth of link 4 (bottom)";
    parameter SI.Length delta_t = 0.02 "Depth of link 3 (top)";
    parameter SI.Position x_c = Data.x_c
      "Stroke centre of the reference; the search for x0 starts there";
    parameter SI.Position amplitude = -0.011
      "Reference amplitude (negative: starts at the left end)";
    parameter SI.Time T_r = 0.4579 "Period of the reference r_x";
    parameter SI.Position r_y = Data.r_y "Height of the horizontal stroke";
    parameter Real Q_x(unit = "1/m2") = 100 "Running weight on the position error";
    parameter Real Q_v(unit = "s2/m2") = 100 "Running weight on the velocity error";
    parameter Real R(unit = "1/(N2.m2.s)") = 10 "Weight of the input energy in J1";
    parameter Real S_x(unit = "1/m2") = 10 "Terminal weight on the position error";
    parameter Real S_v(unit = "s2/m2") = 10 "Terminal weight on the velocity error";
    parameter Real L_b(unit = "1/m2") = 200 "Weight on (delta_b - delta_min)^2 in J2";
    parameter Real L_t(unit = "1/m2") = 200 "Weight on (delta_t - delta_min)^2 in J2";
    parameter SI.Length delta_min = 0.01
      "Depth at which the mass penalty of J2 vanishes (lower bound of the box)";
    // by default the springs are unloaded at the stroke centre (SPEC sec. 3): x0 = x_c
    parameter SI.Angle theta4_rest = Data.theta4_rest "Rest angle of the k_b spring (th4)";
    parameter SI.Angle q4_rest = Data.q4_rest "Rest angle of the k_t spring (q4)";

    output SI.Position x(start = x_c + amplitude, fixed = true)
      "End-effector x on the zero dynamics";
    output SI.Velocity xdot(start = 0, fixed = true) "End-effector velocity in x";
    output SI.Torque tau "Feedforward torque tau_0 that keeps y = r_y";
    output SI.Position r_x "Reference x_c + amplitude cos(2 pi t / T_r)";
    output SI.Velocity r_xdot "Time derivative of r_x";
    output Real accuracy(start = 0, fixed = false)
      "int_0^t eps' Q eps ds + eps(t)' S eps(t): the accuracy part of J1 when t = T_r";
    output Real energy(unit = "N2.m2.s", start = 0, fixed = true)
      "int_0^t tau^2 ds: the input energy, weighted by R in J1";
    output Real J1 "accuracy + R energy (paper eq. 13 at t = T_r)";
    output Real J2 "J1 + delta' L delta (paper eq. 14)";
    output SI.Mass mass "Total mass of the four links";
    output SI.Mass m3 "Mass of link 3 (top)";
    output SI.Mass m4 "Mass of link 4 (bottom)";
    output SI.SquaredFrequency Omega
      "d/dx(gamma/alpha) at x0: > 0 means a centre (periodic orbits)";
    output SI.Position x0 "Equilibrium of the zero dynamics, gamma(x0) = 0";

  protected
    Real alpha "Coefficient of xdd (Bperp = (B2, -B1) normalisation)";
    Real beta "Coefficient of xd^2";
    Real gamma "Spring term";
    SI.Acceleration r_xddot "Second time derivative of r_x";
    Real eps[2] "Tracking error (x - r_x, xdot - r_xdot)";
    Real epsdot[2] "Time derivative of eps";
    SI.Mass m[4] "Link masses";
    final parameter Real w = 2*Data.pi/T_r "Angular frequency of the reference";
    final parameter SI.Position x_centre(fixed = false) "Equilibrium x0";
    final parameter SI.SquaredFrequency Omega_centre(fixed = false) "Omega at x0";

  initial equation
    accuracy = S_x*eps[1]^2 + S_v*eps[2]^2;
    // once per run: Newton on gamma from the stroke centre
    (x_centre, Omega_centre) = Functions.zeroDynamicsCentre(x_c, r_y, k_b, k_t, delta_b,
      delta_t, theta4_rest, q4_rest);

  equation
    // zero dynamics (paper sec. 3)
    der(x) = xdot;
    (alpha, beta, gamma) = Functions.zeroDynamicsCoefficients(x, r_y, k_b, k_t, delta_b,
      delta_t, theta4_rest, q4_rest);
    alpha*der(xdot) + beta*xdot^2 + gamma = 0;
    tau = Functions.zeroDynamicsTorque(x, xdot, r_y, k_b, k_t, delta_b, delta_t, theta4_rest,
      q4_rest);

    // reference and running costs (SPEC sec. 6, t* = 0 so s = t)
    r_x = x_c + amplitude*cos(w*time);
    r_xdot = -amplitude*w*sin(w*time);
    r_xddot = -amplitude*w^2*cos(w*time);
    eps = {x - r_x, xdot - r_xdot};
    epsdot = {xdot - r_xdot, der(xdot) - r_xddot};
    // accuracy carries the terminal term eps(t)' S eps(t) through its derivative, so that
    // the state equals SPEC's definition whenever the run is stopped (at T_r: J1)
    der(accuracy) = Q_x*eps[1]^2 + Q_v*eps[2]^2 + 2*(S_x*eps[1]*epsdot[1] + S_v*eps[2]*epsdot[2]);
    der(energy) = tau^2;
    J1 = accuracy + R*energy;
    J2 = J1 + L_b*(delta_b - delta_min)^2 + L_t*(delta_t - delta_min)^2;

    // design quantities that depend on the parameters only
    m = Functions.linkMasses(delta_b, delta_t); // the first output: the masses
    mass = sum(m);
    m3 = m[3];
    m4 = m[4];
    x0 = x_centre;
    Omega = Omega_centre;
  end ZeroDynamics;

  partial block OrbitalStabilizerInterface
    "Interface of the orbital stabilizer (paper sec. 4): zeta = (I, e, edot) driven to 0 by LQR"
    /* The law, for the design p = (k_b, k_t, delta_b, delta_t) and the T_q-periodic orbit
       (xbar(t), xbardot(t)) of the zero dynamics started at (x_start, 0):

         u = tau_0(x, xdot, y, ydot) + tau_v(x, y) v          (input-output linearisation,
                                                              tau_0 = -f_y/g_y, tau_v = 1/g_y)
         e = y - r_y, edot = ydot,
         I = xdot^2 - Psi(x_start, x) [0^2 - 2 int_{x_start}^x Psi(z, x_start) gamma/alpha dz]
             with Psi(a, b) = exp(-2 int_a^b beta/alpha dz)   (Shiriaev's integral, zero
                                                              on the orbit)
         v = -(1/Rc) (2 xdot g_v(x, e)/alpha(x), 0, 1) P(phase) zeta,  zeta = (I, e, edot),

       where g_v = alpha g_x/g_y is the input factor of the transverse dynamics and P is the
       T_q-periodic positive-definite solution of the Riccati equation
         Pdot + A' P + P A + Qc = P B Rc^-1 B' P,   Qc = diag(Qc_I, Qc_e, Qc_edot),
       with A(t), B(t) the linearisation of the zeta dynamics along the orbit. The phase
       in [0, 1) indexes P: the orbit point nearest to (x, xdot) in the normalised metric
       (x/Delta_1, xdot/Delta_2), Delta the ranges of x and xdot on the orbit; dist is that
       normalised distance d((x, xdot), Gamma_x), the quantity plotted in the paper's
       figures. An implementation (the C FMU) precomputes the orbit, T_q and P(t). */
    parameter SI.RotationalSpringConstant k_b = 0.128323
      "Stiffness of the bottom spring (link 4 to ground)";
    parameter SI.RotationalSpringConstant k_t = 0
      "Stiffness of the top spring (joint E, links 3-4)";
    parameter SI.Length delta_b = 0.02 "Depth of link 4 (bottom)";
    parameter SI.Length delta_t = 0.02 "Depth of link 3 (top)";
    parameter SI.Position r_y = Data.r_y
      "Height of the horizontal stroke (virtual constraint y = r_y)";
    parameter SI.Position x_start = -0.0235 "Start of the target orbit, at rest: (x_start, 0)";
    parameter Real Qc_I = 100 "LQR weight on the transverse coordinate I";
    parameter Real Qc_e = 500 "LQR weight on e = y - r_y";
    parameter Real Qc_edot = 100 "LQR weight on edot";
    parameter Real Rc = 1 "LQR weight on the input v";

    input SI.Position x "Measured end-effector x";
    input SI.Position y "Measured end-effector y";
    input SI.Velocity xdot "Measured end-effector velocity in x";
    input SI.Velocity ydot "Measured end-effector velocity in y";
    output SI.Torque u "Torque on the crank";
    output SI.Position e "Tracking error y - r_y";
    output SI.Velocity edot "Time derivative of e";
    output Real I(unit = "m2/s2") "Transverse coordinate (Shiriaev's integral), 0 on the orbit";
    output Real phase(unit = "1") "Phase on the orbit in [0, 1), index of P";
    output Real dist(unit = "1") "Normalised distance of (x, xdot) from the orbit";
    output SI.Time T_q "Period of the target orbit of the zero dynamics";
  end OrbitalStabilizerInterface;

  model MechanismUnforced "Mechanism with u = 0: free oscillation, E must stay constant"
    // a top-level input cannot be simulated: bind it in a component
    Mechanism mechanism(u = 0);
  end MechanismUnforced;

  model MechanismTestTorque "Mechanism driven by the test torque u = 0.01 sin(2 pi t / 0.4)"
    parameter SI.Torque u_amplitude = 0.01 "Amplitude of the test torque";
    parameter SI.Time u_period = 0.4 "Period of the test torque";
    Mechanism mechanism(u = u_amplitude*sin(2*Data.pi*time/u_period));
  end MechanismTestTorque;

  model MechanismMinimalFormTestTorque "MechanismMinimalForm driven by the same test torque"
    parameter SI.Torque u_amplitude = 0.01 "Amplitude of the test torque";
    parameter SI.Time u_period = 0.4 "Period of the test torque";
    MechanismMinimalForm mechanism(u = u_amplitude*sin(2*Data.pi*time/u_period));
  end MechanismMinimalFormTestTorque;

end SynergisticDesign;
