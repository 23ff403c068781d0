"""Measurement uncertainty carried through the virtual points and the coupling.

* :mod:`.variance`: variance of each measured FRF entry (coherence and
  averages, or a noise model);
* :mod:`.linear`: first-order propagation into coupled FRFs and connector forces;
* :mod:`.montecarlo`: seeded Monte Carlo on local processes or a Dask cluster;
* :mod:`.bands`: confidence bands, noise-dominated flags, band coverage of a
  test, bands on peaks and path shares.

See ``docs/uncertainty.md``.
"""
from .bands import (
                    Band,
                    PeakBands,
                    PickPeaks,
                    agreement,
                    band_coverage,
                    linear_band,
                    linear_peak_and_share_bands,
                    linear_peak_bands,
                    linear_share_bands,
                    noise_dominated,
                    peak_bands,
                    robust_std,
                    sample_band,
                    sample_std,
                    share_bands,
)
from .linear import FirstOrder, LinearResult, first_order, first_order_forces, linear_force_variance, linear_variance
from .model import HybridModel, connector_forces, path_shares
from .montecarlo import ConnectorForces, CoupledFRFs, SchedulerError, monte_carlo, perturbed, stderr_progress
from .variance import check_coherence, coherence_variance, frf_variance, noise_model_variance

__all__ = ["HybridModel", "connector_forces", "path_shares", "check_coherence", "coherence_variance",
           "frf_variance", "noise_model_variance", "FirstOrder", "first_order", "first_order_forces", "LinearResult",
           "linear_force_variance", "linear_variance",
           "ConnectorForces", "CoupledFRFs", "SchedulerError", "monte_carlo", "perturbed", "stderr_progress",
           "Band", "PeakBands", "PickPeaks", "agreement", "band_coverage", "linear_band", "noise_dominated",
           "linear_peak_bands", "linear_share_bands", "linear_peak_and_share_bands", "peak_bands", "robust_std",
           "sample_band", "sample_std", "share_bands"]
