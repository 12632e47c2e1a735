//! The page: plain HTML, CSS and JavaScript, embedded in the binary (no CDN, no build step;
//! it works offline), served at `/`.

/// `index.html`.
pub(crate) const INDEX: &str = include_str!("page/index.html");
/// `app.js`: the page's code, over the JSON API only.
pub(crate) const APP: &str = include_str!("page/app.js");
/// `style.css`.
pub(crate) const STYLE: &str = include_str!("page/style.css");
