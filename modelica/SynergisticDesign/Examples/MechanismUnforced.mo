within SynergisticDesign.Examples;
model MechanismUnforced "Mechanism with u = 0: free oscillation about the stroke centre, E constant"
  extends SynergisticDesign.Icons.Example;
  SynergisticDesign.Mechanism mechanism(u = 0, k_b = 0.3, k_t = 0.3, x_start = -0.0105, y_start = 0.175) "The plant, released at rest 2 mm right of the stroke centre";
  annotation(experiment(StartTime = 0, StopTime = 1, Interval = 0.01, Tolerance = 1e-10), Documentation(info = "<html>
<p>The plant with both springs at 0.3 N.m/rad, released at rest from (x_c + 0.002, r_y) =
(-0.0105, 0.175) m: it oscillates through the stroke centre, and the total energy E is constant.
This is the unforced run of <code>make crosscheck</code> (<code>configs/crosscheck.toml</code>).</p>
</html>"));
end MechanismUnforced;
