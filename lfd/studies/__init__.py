"""Studies: the command-line tools that read finished runs to compare, pool and plot them."""
