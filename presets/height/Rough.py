import bpy
ob = bpy.context.active_object
s = (ob.analytic_bump.source or ob).analytic_bump
s.pattern = 'ROUGH'
s.rough_cells = 6
s.rough_octaves = 4.0
s.rough_roughness = 0.5
s.rough_seed = 0
s.amplitude = 0.006
s.use_raw_matrix = False
s.scale = (1.0, 1.0)
s.rotation = 0.0
s.shear = 0.0
s.period_min = (0.0, 0.0)
s.period_max = (1.0, 1.0)
s.offset = (0.0, 0.0)
s.pole_fade = 0.0
