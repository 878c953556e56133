title: "Co-designed compliance for a multi-articular leg"
author: "the legmodel authors"
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [".venv/*", "node_modules/*", "cache/*", "results/*", "notebooks/*", "_build/*", "README.md", ".pytest_cache/*", ".ruff_cache/*", "**/.ipynb_checkpoints", "benchmarks/*", "tests/*"]

execute:
  execute_notebooks: "off"   # papermill has run them (make book); the build only renders

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  extra_footer: "Every number on these pages is computed by the legmodel package when the book is built."

sphinx:
  local_extensions:
    offline: book/_ext
  config:
    html_favicon: "book/favicon.png"
    # the figures are 200-dpi PNGs shown at half their pixels: Sphinx would wrap each in a link to
    # the file, and a click would leave the page instead of opening the enlarge overlay
    html_scaled_image_link: false
    html_context: {"default_mode": "light"}
    html_extra_path: ["book/_vendor"]
    mathjax_path: "../mathjax/tex-chtml.js"
    # plotly from the vendored assets; the figure overlay, fit-tables.js and legmodel.css from book/_static
    html_js_files: ["../plotly.min.js", "enlarge.js", "fit-tables.js"]
    html_static_path: ["book/_static"]
    html_css_files: ["legmodel.css"]
    nb_ipywidgets_js:
      "../require.js": {}
      "../require-config.js": {}
      "../html-manager/embed-amd.js": {"data-jupyter-widgets-cdn-only": "false"}
    suppress_warnings: ["mystnb.unknown_mime_type"]
    # text/markdown outputs (our tables) as GitHub-flavoured Markdown: CommonMark, the default, has no tables
    nb_render_markdown_format: "gfm"
    html_theme_options:
      use_download_button: true  # the executed notebook (.ipynb) and the page (print to PDF)
      use_fullscreen_button: false
      search_bar_text: "Search this book..."
