"""The numbers of render.Skyline's model (its module docstring gives the model), shared by its NumPy trace
and by the kernel that traces it under a moving camera (render.skyline_retrace)."""

FLOOR, COLUMN = 3.2, 2.6  # m, the window grid
PANE = (1.5, 1.4)  # m, a window's width and height
ROW_STEP, ROW_HEIGHT, ROW_HAZE = 0.7, 0.4, 0.35  # per row farther: distance, height and haze growth
SPIRE = (0.125, 0.12, 0.6)  # the chance of a mast, its height (of the building's) and width (m)
COOL_WINDOW = (0.75, 0.85, 1.0)
MAX_ROWS = 4
GROUND_GLOW = 0.35  # the glow's share the ground below the horizon shows (its light off the haze)
SKY, GROUND, BAND = 0, 1, 2  # what a pixel's top edge sees
HAZE_REACH = 7.0  # the glow is drawn up to this many haze_heights (it is then below 1e-3 of its colour)
TALLEST = 1.65  # the tallest building (mast included) as a multiple of its row's height
