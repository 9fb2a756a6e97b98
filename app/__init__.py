"""splatview's application: GL context, render passes, viewer, jobs and the CLI."""
