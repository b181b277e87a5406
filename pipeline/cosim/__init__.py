"""Co-simulation: a `System` of FMU components and connections, the `Master` that runs it,
and its views: the plant + controller closed loop, the SSP file and the Ecos structure;
`fast_loop.FastMaster` runs the Master's steps in C (`make cosim`)."""
