select: false
init: kmeans
coarse: 1
