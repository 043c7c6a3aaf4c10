select: false
coarse: 1
