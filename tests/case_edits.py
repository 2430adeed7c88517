"""Edits of case dicts shared by the case-validation and CLI tests."""


def set_section(section, **values):
    """An edit that sets ``values`` in ``[section]`` of a case dict."""
    def change(d):
        d.setdefault(section, {}).update(values)
    return change


def set_body(n, **values):
    """An edit that sets ``values`` on ``bodies[n]`` of a case dict."""
    def change(d):
        d["bodies"][n].update(values)
    return change
