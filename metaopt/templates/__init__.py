"""Files ``python -m metaopt new-optimizer NAME`` copies for a plugin author (:mod:`metaopt.cli.plugin`)."""
