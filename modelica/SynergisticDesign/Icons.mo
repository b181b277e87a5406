within SynergisticDesign;
package Icons "Icons of the library (the MSL's Modelica.Icons in style; no MSL needed)"
  extends SynergisticDesign.Icons.IconsPackage;

  partial package Package "Icon of a package"
    annotation(Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Rectangle(lineColor = {200, 200, 200}, fillColor = {248, 248, 248}, fillPattern = FillPattern.HorizontalCylinder, extent = {{-100, -100}, {100, 100}}, radius = 25), Rectangle(lineColor = {128, 128, 128}, extent = {{-100, -100}, {100, 100}}, radius = 25)}), Documentation(info = "<html><p>The icon of a package.</p></html>"));
  end Package;

  partial package ExamplesPackage "Icon of a package of runnable examples"
    extends SynergisticDesign.Icons.Package;
    annotation(Icon(graphics = {Polygon(origin = {8, 14}, lineColor = {78, 138, 73}, fillColor = {78, 138, 73}, pattern = LinePattern.None, fillPattern = FillPattern.Solid, points = {{-58, 46}, {42, -14}, {-58, -74}, {-58, 46}})}), Documentation(info = "<html><p>The icon of a package of examples.</p></html>"));
  end ExamplesPackage;

  partial package FunctionsPackage "Icon of a package of functions"
    extends SynergisticDesign.Icons.Package;
    annotation(Icon(graphics = {Text(textColor = {102, 102, 102}, extent = {{-90, -90}, {90, 90}}, textString = "f")}), Documentation(info = "<html><p>The icon of a package of functions.</p></html>"));
  end FunctionsPackage;

  partial package InterfacesPackage "Icon of a package of partial classes"
    extends SynergisticDesign.Icons.Package;
    annotation(Icon(graphics = {Polygon(origin = {20, 0}, lineColor = {64, 64, 64}, fillColor = {255, 255, 255}, fillPattern = FillPattern.Solid, points = {{-10, 70}, {10, 70}, {40, 20}, {80, 20}, {80, -20}, {40, -20}, {10, -70}, {-10, -70}}), Polygon(fillColor = {102, 102, 102}, pattern = LinePattern.None, fillPattern = FillPattern.Solid, points = {{-100, 20}, {-60, 20}, {-30, 70}, {-10, 70}, {-10, -70}, {-30, -70}, {-60, -20}, {-100, -20}})}), Documentation(info = "<html><p>The icon of a package of interfaces.</p></html>"));
  end InterfacesPackage;

  partial package TypesPackage "Icon of a package of type definitions"
    extends SynergisticDesign.Icons.Package;
    annotation(Icon(graphics = {Text(textColor = {128, 128, 128}, extent = {{-90, -90}, {90, 90}}, textString = "T")}), Documentation(info = "<html><p>The icon of a package of types.</p></html>"));
  end TypesPackage;

  partial package IconsPackage "Icon of a package of icons"
    extends SynergisticDesign.Icons.Package;
    annotation(Icon(graphics = {Polygon(origin = {-8, 14}, lineColor = {64, 64, 64}, fillColor = {191, 191, 191}, fillPattern = FillPattern.Solid, points = {{-15, 94}, {-80, 30}, {40, 30}, {40, 94}}, smooth = Smooth.Bezier)}), Documentation(info = "<html><p>The icon of the package of icons.</p></html>"));
  end IconsPackage;

  partial class Information "Icon of a documentation class"
    annotation(Icon(graphics = {Ellipse(lineColor = {75, 138, 73}, fillColor = {75, 138, 73}, fillPattern = FillPattern.Solid, extent = {{-100, -100}, {100, 100}}), Text(textColor = {255, 255, 255}, extent = {{-80, -80}, {80, 80}}, textString = "i")}), Documentation(info = "<html><p>The icon of a documentation class.</p></html>"));
  end Information;

  partial function Function "Icon of a function"
    annotation(Icon(graphics = {Text(textColor = {0, 0, 255}, extent = {{-150, 105}, {150, 145}}, textString = "%name"), Ellipse(lineColor = {108, 88, 49}, fillColor = {255, 215, 136}, fillPattern = FillPattern.Solid, extent = {{-100, -100}, {100, 100}}), Text(textColor = {108, 88, 49}, extent = {{-90, -90}, {90, 90}}, textString = "f")}), Documentation(info = "<html><p>The icon of a function.</p></html>"));
  end Function;

  partial model Example "Icon of an example"
    annotation(Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Ellipse(lineColor = {75, 138, 73}, fillColor = {255, 255, 255}, fillPattern = FillPattern.Solid, extent = {{-100, -100}, {100, 100}}), Polygon(lineColor = {0, 0, 255}, fillColor = {75, 138, 73}, pattern = LinePattern.None, fillPattern = FillPattern.Solid, points = {{-36, 60}, {64, 0}, {-36, -60}, {-36, 60}})}), Documentation(info = "<html><p>The icon of an example.</p></html>"));
  end Example;

  partial model Linkage "Icon of a model of the five-bar linkage"
    annotation(Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Rectangle(lineColor = {0, 0, 0}, fillColor = {255, 255, 255}, fillPattern = FillPattern.Solid, extent = {{-100, -100}, {100, 100}}), Line(points = {{-70, -60}, {-60, -10}, {10, 50}, {40, 10}, {60, -60}}, color = {0, 0, 127}, thickness = 1), Ellipse(fillColor = {0, 0, 0}, fillPattern = FillPattern.Solid, extent = {{-76, -66}, {-64, -54}}), Ellipse(fillColor = {0, 0, 0}, fillPattern = FillPattern.Solid, extent = {{54, -66}, {66, -54}}), Ellipse(lineColor = {238, 46, 47}, fillColor = {238, 46, 47}, fillPattern = FillPattern.Solid, extent = {{4, 44}, {16, 56}}), Text(textColor = {0, 0, 255}, extent = {{-150, 110}, {150, 150}}, textString = "%name")}), Documentation(info = "<html><p>The icon of the linkage models: the ground pivots A and B (black), the end-effector D (red).</p></html>"));
  end Linkage;

  annotation(Documentation(info = "<html><p>Icons in the style of the Modelica Standard Library's <code>Modelica.Icons</code>, declared here so that the library does not need the MSL.</p></html>"));
end Icons;
