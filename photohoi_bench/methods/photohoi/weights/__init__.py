"""Shipped weights of the PhotoHOI priors (photohoi-v1.npz, photohoi-v2.npz, photohoi-v3.npz), each with its model card (<id>.md); a package so that wheels carry them."""
