"""Gymnasium environments of the push world (registered by ``import relopush_env``)."""
