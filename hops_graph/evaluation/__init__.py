"""Evaluation: ``metrics`` computes every measure for every solver against a capture's ``gt/``
(its steps in ``checks``, ``body``, ``objects`` and ``contacts``, the pure measures in
``measures``, the shared report and context in ``context``, the settings in ``config``)."""
