"""jaxcr: JAX-vectorised batch experiments for IAPF pre-grasp planning of a
Hooke-joint continuum robot (see README.md and docs/MODEL.md)."""

__version__ = "0.1.0"
