"""The experiment layer and composition root: scenario catalog, episodes, campaigns, reports, CLI."""
