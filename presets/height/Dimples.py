import bpy
ob = bpy.context.active_object
s = (ob.analytic_bump.source or ob).analytic_bump
s.pattern = 'DIMPLES'
s.dimples_cells = 8
s.dimples_radius = 0.42
s.dimples_crate = 0.0
s.amplitude = 0.01
s.use_raw_matrix = False
s.scale = (1.0, 1.0)
s.rotation = 0.0
s.shear = 0.0
s.period_min = (0.0, 0.0)
s.period_max = (1.0, 1.0)
s.offset = (0.0, 0.0)
s.pole_fade = 0.0
