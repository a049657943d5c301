"""mtb-mbs: Exudyn model of a magnetic track brake frame, reduced models and stability toolkit."""
__version__ = "0.1.0"
