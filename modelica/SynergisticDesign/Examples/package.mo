within SynergisticDesign;
package Examples "The simulations the project runs, each with its experiment"
  extends SynergisticDesign.Icons.ExamplesPackage;
  annotation(Documentation(info = "<html>
<p>Every simulation of the library that the project runs (the tests and <code>make
crosscheck</code> compare each with the C FMUs), with its experiment annotation (stop time,
output interval, tolerance). The mechanism examples bind the input u of the plant, which is a
top-level input in <a href=\"modelica://SynergisticDesign.Mechanism\">Mechanism</a> and
<a href=\"modelica://SynergisticDesign.MechanismMinimalForm\">MechanismMinimalForm</a>, in a
component <code>mechanism</code>; the zero-dynamics examples extend
<a href=\"modelica://SynergisticDesign.ZeroDynamics\">ZeroDynamics</a> at a design.</p>
<p>The tolerance of the annotations is that of the FMUs' default experiments (1e-10); the
cross-checks against the FMUs run both sides at 1e-12.</p>
</html>"));
end Examples;
