# Filled in by the module's issue.
