nx: 10
ny: 10
