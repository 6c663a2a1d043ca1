"""Shipped weights of the PhotoHOI priors (photohoi-v1.npz) and their model card; a package so that wheels carry them."""
