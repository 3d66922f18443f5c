class UserError(Exception):
    """A problem with the user's input: printed as one clear line, exit status 1."""
