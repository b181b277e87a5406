within SynergisticDesign.Examples;
model MechanismTestTorque "Mechanism driven by the test torque u = 0.01 sin(2 pi t / 0.4)"
  extends SynergisticDesign.Icons.Example;
  parameter SI.Torque u_amplitude = 0.01 "Amplitude of the test torque";
  parameter SI.Period u_period(min = 1e-6) = 0.4 "Period of the test torque";
  SynergisticDesign.Mechanism mechanism(u = u_amplitude*sin(2*Constants.pi*time/u_period), k_b = 0.3, k_t = 0.3, x_start = -0.0105, y_start = 0.175) "The plant, from rest 2 mm right of the stroke centre";
  annotation(experiment(StartTime = 0, StopTime = 1, Interval = 0.01, Tolerance = 1e-10), Documentation(info = "<html>
<p>The plant of <a href=\"modelica://SynergisticDesign.Examples.MechanismUnforced\">MechanismUnforced</a>
driven by a sinusoidal torque on the crank: the torque does work (E changes by about 7e-4 J), so
comparing two implementations exercises the input map too.</p>
</html>"));
end MechanismTestTorque;
