"""shipgnc research core: interfaces, simulator, scenarios, metrics, analysis, campaigns, CLI."""
__version__ = "0.1.0"
