within ;
package SynergisticDesign "Underactuated five-bar mechanism with two springs: structure-control co-design (Tilli et al.)"
  extends SynergisticDesign.Icons.Package;
  import SI = SynergisticDesign.Units.SI;

  annotation(version = "0.1.0", versionDate = "2026-12-16", Documentation(info = "<html>
<p>The case study of Tilli, Bosso, Ruggiano and Samor&igrave;, <em>Periodic motion optimization
for an underactuated mechanical system through synergistic structure-control design</em>, as a
Modelica library: a five-bar linkage A-C-D-E-B with the end-effector D, a torque u on the crank
(joint A), a torsional spring k_b between link 4 and the frame and a torsional spring k_t at
joint E, links 3 and 4 of adjustable depth.</p>
<ul>
<li><a href=\"modelica://SynergisticDesign.Mechanism\">Mechanism</a>: the plant as the
constrained equations of motion (paper eq. 1, an index-3 DAE in the four joint angles);</li>
<li><a href=\"modelica://SynergisticDesign.MechanismMinimalForm\">MechanismMinimalForm</a>: the same
plant in minimal coordinates chi = (x, y) (paper eq. 5), the form of the C FMU <code>Mechanism</code>;</li>
<li><a href=\"modelica://SynergisticDesign.ZeroDynamics\">ZeroDynamics</a>: the zero dynamics on
y = r_y with the design costs J1 and J2 (paper eqs. 13-14);</li>
<li><a href=\"modelica://SynergisticDesign.OrbitalStabilizerInterface\">OrbitalStabilizerInterface</a>:
the interface of the orbital stabilizer of paper Sec. 4;</li>
<li><a href=\"modelica://SynergisticDesign.Examples\">Examples</a>: every simulation the project
runs, with its experiment settings.</li>
</ul>
<p>The models are the Modelica counterpart of the project's FMI Co-Simulation FMUs (written in C):
parameters, inputs and outputs have the FMUs' names, defaults, units and ranges, and the models
check the same domain conditions with the same thresholds (a test holds the two against each
other). See the <a href=\"modelica://SynergisticDesign.UsersGuide\">UsersGuide</a> for the
conventions.</p>
<p>The library is self-contained: it does not load the Modelica Standard Library. Its types
<a href=\"modelica://SynergisticDesign.Units.SI\">Units.SI</a> are declared exactly as the
same-named types of <code>Modelica.Units.SI</code> (MSL 4.0.0); to use the MSL's, replace the
import <code>SI = SynergisticDesign.Units.SI</code> of this package by
<code>SI = Modelica.Units.SI</code>.</p>
</html>", revisions = "<html>
<ul>
<li>0.1.0 (2026-12-16): first release as a library (directory package, annotations, asserts
for the domain of the minimal form, the FMUs' parameters).</li>
</ul>
</html>"));
end SynergisticDesign;
