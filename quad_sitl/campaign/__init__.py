"""Campaigns: Monte Carlo trials, failure escalations and controller matrices (issue 17).

``spec`` reads and validates a campaign file, ``trials`` samples and flies trials in batches,
``runner`` runs chunks of trials on Dask and streams them to Parquet, ``report`` aggregates them.
See docs/campaigns.md.
"""
