within SynergisticDesign;
package Units "Types with units: the SI types of Modelica.Units.SI, and the derived units of the weights"
  extends SynergisticDesign.Icons.TypesPackage;

  package SI "Subset of Modelica.Units.SI (MSL 4.0.0), declared exactly as there"
    extends SynergisticDesign.Icons.TypesPackage;
    type Angle = Real(final quantity = "Angle", final unit = "rad", displayUnit = "deg");
    type Length = Real(final quantity = "Length", final unit = "m");
    type Position = Length;
    type Time = Real(final quantity = "Time", final unit = "s");
    type AngularVelocity = Real(final quantity = "AngularVelocity", final unit = "rad/s");
    type AngularAcceleration = Real(final quantity = "AngularAcceleration", final unit = "rad/s2");
    type Velocity = Real(final quantity = "Velocity", final unit = "m/s");
    type Acceleration = Real(final quantity = "Acceleration", final unit = "m/s2");
    type Period = Real(final quantity = "Time", final unit = "s");
    type Mass = Real(quantity = "Mass", final unit = "kg", min = 0);
    type MomentOfInertia = Real(final quantity = "MomentOfInertia", final unit = "kg.m2");
    type Force = Real(final quantity = "Force", final unit = "N");
    type Torque = Real(final quantity = "Torque", final unit = "N.m");
    type RotationalSpringConstant = Real(final quantity = "RotationalSpringConstant", final unit = "N.m/rad");
    type Energy = Real(final quantity = "Energy", final unit = "J");
    annotation(Documentation(info = "<html>
<p>The types of <code>Modelica.Units.SI</code> (Modelica Standard Library 4.0.0) that the library
uses, with the same names, quantities, units, display units and minima. A model that declares
<code>SI.Angle</code> has the same attributes whether <code>SI</code> is this package or the
MSL's.</p>
</html>"));
  end SI;

  type SquaredFrequency = Real(final quantity = "SquaredFrequency", final unit = "s-2") "Unit of Omega = d/dx(gamma/alpha), the squared angular frequency of small oscillations";
  type Dimensionless = Real(final unit = "1") "A dimensionless quantity (a cost, a phase, a normalised distance)";
  type PositionCostWeight = Real(final unit = "m-2", min = 0) "Weight of a squared position error (m2) in a dimensionless cost";
  type PositionCostRate = Real(final unit = "m-2.s-1", min = 0) "Weight of a squared position error (m2) in a dimensionless cost integrated over time";
  type VelocityCostWeight = Real(final unit = "s2.m-2", min = 0) "Weight of a squared velocity error (m2/s2) in a dimensionless cost";
  type VelocityCostRate = Real(final unit = "s.m-2", min = 0) "Weight of a squared velocity error (m2/s2) in a dimensionless cost integrated over time";
  type InputEnergy = Real(final unit = "N2.m2.s") "Time integral of a squared torque";
  type InputEnergyWeight = Real(final unit = "N-2.m-2.s-1", min = 0) "Weight of an input energy (N2.m2.s) in a dimensionless cost";
  type TransverseCoordinate = Real(final unit = "m2/s2") "Shiriaev's integral I(x, xdot): a squared velocity";

  annotation(Documentation(info = "<html>
<p><a href=\"modelica://SynergisticDesign.Units.SI\">SI</a> holds the types of
<code>Modelica.Units.SI</code>; the types here are the derived units of the cost weights that the
MSL does not name. They make the costs J1 and J2 of
<a href=\"modelica://SynergisticDesign.ZeroDynamics\">ZeroDynamics</a> dimensionless:</p>
<pre>
  J1 = int_0^T_r (Q_x eps1^2 + Q_v eps2^2) dt + S_x eps1(T_r)^2 + S_v eps2(T_r)^2 + R int_0^T_r tau^2 dt
</pre>
<p>with eps1 in m and eps2 in m/s: Q_x in m-2.s-1, Q_v in s.m-2 (the running weights carry the
1/s of the time integral), S_x in m-2, S_v in s2.m-2, R in N-2.m-2.s-1; L_b, L_t of J2 in
m-2.</p>
<p>Unit strings follow the MSL's style (Modelica Language Specification, Sec. 19.1): products
with '.', negative exponents rather than '1/...'. They are dimensionally equal to the strings of
the FMUs' model descriptions (\"1/m2\" = \"m-2\", \"1/s2\" = \"s-2\"); the test suite compares the
two as exponents of the base units.</p>
</html>"));
end Units;
