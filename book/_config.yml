title: "vpush: decoding a learned push-recovery policy"
author: "the vpush authors"
copyright: "2026"
only_build_toc_files: true
execute:
  execute_notebooks: "off"   # papermill executes the notebooks (book/build.py); the book renders them
repository:
  url: ""
html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  use_download_button: false
launch_buttons:
  notebook_interface: ""
sphinx:
  extra_extensions:
    - "sphinx-mathjax-offline"
    - "sphinx.ext.graphviz"
  config:
    html_static_path: ["_static"]
    html_js_files: ["plotly.min.js"]
    html_theme_options:
      use_download_button: false
      use_fullscreen_button: false
      use_repository_button: false
      use_issues_button: false
      use_edit_page_button: false
    nb_render_markdown_format: "myst"
    nb_ipywidgets_js: {}   # progress bars are widgets (ipywidgets); no script from a CDN, the book stays offline
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_show_sourcelink: false
    graphviz_output_format: "svg"
