import bpy
ob = bpy.context.active_object
s = (ob.analytic_bump.source or ob).analytic_bump
s.pattern = 'WAVES'
s.waves_waves_x = 6
s.waves_waves_y = 2
s.waves_sharpness = 0.35
s.waves_cross = 0.25
s.amplitude = 0.012
s.use_raw_matrix = False
s.scale = (1.0, 1.0)
s.rotation = 0.0
s.shear = 0.0
s.period_min = (0.0, 0.0)
s.period_max = (1.0, 1.0)
s.offset = (0.0, 0.0)
s.pole_fade = 0.0
