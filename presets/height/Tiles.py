import bpy
ob = bpy.context.active_object
s = (ob.analytic_bump.source or ob).analytic_bump
s.pattern = 'TILES'
s.tiles_per_row = 10
s.tiles_rows = 12
s.tiles_curvature = 0.5
s.tiles_lip = 0.15
s.amplitude = 0.01
s.use_raw_matrix = False
s.scale = (1.0, 1.0)
s.rotation = 0.0
s.shear = 0.0
s.period_min = (0.0, 0.0)
s.period_max = (1.0, 1.0)
s.offset = (0.0, 0.0)
s.pole_fade = 0.0
