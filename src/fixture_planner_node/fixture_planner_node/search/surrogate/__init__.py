"""The BO surrogates: :mod:`.kernels` (the geometry-model mixed kernel on the 15-d features) and
:mod:`.gp` (an exact GP with rank-1 updates and marginal-likelihood fits)."""
from .gp import GPHyper, IncrementalGP, fit_hyperparameters, log_marginal_likelihood, standardise
from .kernels import MixedKernel, continuous_kernel, mixed_kernel, model_kernel

__all__ = ["GPHyper", "IncrementalGP", "MixedKernel", "continuous_kernel", "fit_hyperparameters",
           "log_marginal_likelihood", "mixed_kernel", "model_kernel", "standardise"]
