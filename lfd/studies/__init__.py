"""Studies: the command-line tools that read finished runs (and run the stages or the API) to compare, pool and plot them."""
