n_components: 16
