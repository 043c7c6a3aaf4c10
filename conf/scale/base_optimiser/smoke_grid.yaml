nx: 3
ny: 3
x_range: [-0.6, 0.6]
y_range: [-0.6, 0.6]
refine: none
