"""Campaigns: many flights of one system on a Dask cluster (execute.py), from a TOML spec (spec.py),
each finished run kept in a store that survives the command (store.py)."""


class CampaignError(Exception):
    """A campaign that cannot start or go on; the message names the spec, key, option or address."""
