import bpy
ob = bpy.context.active_object
s = (ob.analytic_bump.source or ob).analytic_bump
s.pattern = 'SCALES'
s.scales_per_row = 8
s.scales_rows = 16
s.scales_radius = 0.62
s.scales_edge = 3.0
s.amplitude = 0.008
s.use_raw_matrix = False
s.scale = (1.0, 1.0)
s.rotation = 0.0
s.shear = 0.0
s.period_min = (0.0, 0.0)
s.period_max = (1.0, 1.0)
s.offset = (0.0, 0.0)
s.pole_fade = 0.0
