within SynergisticDesign;
package UsersGuide "User's Guide"
  extends SynergisticDesign.Icons.Information;

  class Conventions "Conventions"
    extends SynergisticDesign.Icons.Information;
    annotation(Documentation(info = "<html>
<ul>
<li>SI units throughout (<a href=\"modelica://SynergisticDesign.Units\">Units</a>); angles in rad,
positive counter-clockwise.</li>
<li>q = (q1, q2, q3, q4): q1 the absolute crank angle, q2..q4 relative angles; th = S q the
absolute link angles (S lower-triangular ones); the end-effector chi = D = (x, y).</li>
<li>Links: 1 = crank A-C (actuated at A), 2 = coupler C-D, 3 = top D-E, 4 = bottom E-B; the
centres of mass at the link midpoints; links 3 and 4 scale in mass and inertia with their depths
delta_t and delta_b.</li>
<li>Springs: k_b between link 4 and the frame, on th4; k_t at joint E, on q4 = th4 - th3.</li>
<li>Names of parameters, inputs and outputs are those of the project's FMUs, with their defaults
and ranges: a model can replace the FMU, and the test suite compares the two.</li>
</ul>
</html>"));
  end Conventions;

  class Domain "The domain of the models"
    extends SynergisticDesign.Icons.Information;
    annotation(Documentation(info = "<html>
<p>The minimal form (and so the zero dynamics) is valid in the domain N where both dyads reach
the end-effector and neither is near its dead point: |sin q2| &ge; 0.02 and |sin q4| &ge; 0.02
(<a href=\"modelica://SynergisticDesign.Constants\">Constants.sinMin</a>). On the zero dynamics
alpha (the input's authority on y, up to a positive factor) must keep its sign (and stay above
ZeroDynamics.alpha_margin_min times its start value, 0 by default: the FMU accepts a design by
the estimated error of its costs instead). The models assert these conditions with the thresholds of the C FMUs;
a run that leaves N stops with the assert's message, as the FMU's run does.</p>
</html>"));
  end Domain;

  class Tools "Tools"
    extends SynergisticDesign.Icons.Information;
    annotation(Documentation(info = "<html>
<p>The project checks the library with rumoca (it compiles, checks the balance and simulates every
model) and with pymoca (it parses and flattens every model), and compares the simulations with
the C FMUs. The library is written in standard Modelica (3.5) and needs no other library; the
annotations (experiment, Documentation, Icon, Dialog, Inline, smoothOrder) are those of the
Modelica Language Specification.</p>
</html>"));
  end Tools;

  class References "References"
    extends SynergisticDesign.Icons.Information;
    annotation(Documentation(info = "<html>
<ul>
<li>A. Tilli, A. Bosso, M. Ruggiano, C. Samor&igrave;: <em>Periodic motion optimization for an
underactuated mechanical system through synergistic structure-control design</em>.</li>
<li>A. Shiriaev, J. W. Perram, C. Canudas-de-Wit: <em>Constructive tool for orbital stabilization
of underactuated nonlinear systems: virtual constraints approach</em>, IEEE TAC 50(8), 2005.</li>
</ul>
</html>"));
  end References;

  annotation(DocumentationClass = true, Documentation(info = "<html>
<p>The library models the case study of the project: the five-bar linkage, its zero dynamics
under the virtual constraint y = r_y with the design costs, and the interface of the orbital
stabilizer. Start with the <a href=\"modelica://SynergisticDesign.Examples\">Examples</a>.</p>
</html>"));
end UsersGuide;
