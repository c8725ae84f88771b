//! The SVG drawing backend: plotters' drawing calls written as SVG elements, with room for the
//! figure's own markup (series groups, dash patterns) between them, in drawing order.

use crate::report::style::escape;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontStyle, FontTransform,
};
use std::cell::RefCell;
use std::fmt::Write;

thread_local! {
    /// The SVG document being drawn on this thread, if any.
    static DOC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// The document being drawn; ended (or dropped on an error) it leaves the thread clean.
pub struct Document;

impl Document {
    pub fn begin((w, h): (u32, u32)) -> Self {
        DOC.with(|d| {
            *d.borrow_mut() = Some(format!(
                "<svg width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" xmlns=\"http://www.w3.org/2000/svg\">\n"
            ))
        });
        Document
    }

    pub fn end(self) -> String {
        let mut text = DOC.with(|d| d.borrow_mut().take()).unwrap_or_default();
        text.push_str("</svg>\n");
        text
    }
}

impl Drop for Document {
    fn drop(&mut self) {
        DOC.with(|d| *d.borrow_mut() = None);
    }
}

/// True while an SVG document is being drawn on this thread.
pub fn drawing() -> bool {
    DOC.with(|d| d.borrow().is_some())
}

/// Appends markup to the SVG document being drawn; nothing when drawing a bitmap.
pub fn markup(text: &str) {
    DOC.with(|d| {
        if let Some(doc) = d.borrow_mut().as_mut() {
            doc.push_str(text);
        }
    });
}

fn colour(c: BackendColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.rgb.0, c.rgb.1, c.rgb.2)
}

fn element(text: String) -> Result<(), DrawingErrorKind<std::fmt::Error>> {
    markup(&text);
    Ok(())
}

fn points(path: impl IntoIterator<Item = BackendCoord>) -> String {
    path.into_iter().fold(String::new(), |mut s, (x, y)| {
        let _ = write!(s, "{x},{y} ");
        s
    })
}

pub struct Backend {
    size: (u32, u32),
}

impl Backend {
    pub fn new(size: (u32, u32)) -> Self {
        Backend { size }
    }
}

type Drawn = Result<(), DrawingErrorKind<std::fmt::Error>>;

impl DrawingBackend for Backend {
    type ErrorType = std::fmt::Error;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Drawn {
        Ok(())
    }

    fn present(&mut self) -> Drawn {
        Ok(())
    }

    fn draw_pixel(&mut self, (x, y): BackendCoord, c: BackendColor) -> Drawn {
        if c.alpha == 0.0 {
            return Ok(());
        }
        element(format!(
            "<rect x=\"{x}\" y=\"{y}\" width=\"1\" height=\"1\" opacity=\"{}\" fill=\"{}\" stroke=\"none\"/>\n",
            c.alpha,
            colour(c)
        ))
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Drawn {
        self.draw_path([from, to], style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        (x0, y0): BackendCoord,
        (x1, y1): BackendCoord,
        style: &S,
        fill: bool,
    ) -> Drawn {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let paint = if fill {
            format!("fill=\"{}\" stroke=\"none\"", colour(c))
        } else {
            format!("fill=\"none\" stroke=\"{}\"", colour(c))
        };
        element(format!(
            "<rect x=\"{x0}\" y=\"{y0}\" width=\"{}\" height=\"{}\" opacity=\"{}\" {paint}/>\n",
            x1 - x0,
            y1 - y0,
            c.alpha
        ))
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Drawn {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        element(format!(
            "<polyline fill=\"none\" opacity=\"{}\" stroke=\"{}\" stroke-width=\"{}\" points=\"{}\"/>\n",
            c.alpha,
            colour(c),
            style.stroke_width(),
            points(path)
        ))
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Drawn {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        element(format!(
            "<polygon opacity=\"{}\" fill=\"{}\" points=\"{}\"/>\n",
            c.alpha,
            colour(c),
            points(path)
        ))
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        (x, y): BackendCoord,
        r: u32,
        style: &S,
        fill: bool,
    ) -> Drawn {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let paint = if fill {
            format!("fill=\"{}\" stroke=\"none\"", colour(c))
        } else {
            format!(
                "fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"",
                colour(c),
                style.stroke_width()
            )
        };
        element(format!(
            "<circle cx=\"{x}\" cy=\"{y}\" r=\"{r}\" opacity=\"{}\" {paint}/>\n",
            c.alpha
        ))
    }

    /// Text as plotters' own SVG backend writes it (its font size scaled by 1/1.24 to
    /// match the bitmap's), so that SVG and PNG look the same.
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        (x, y): BackendCoord,
    ) -> Drawn {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let anchor = match style.anchor().h_pos {
            HPos::Left => "start",
            HPos::Right => "end",
            HPos::Center => "middle",
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => "0.76em",
            VPos::Center => "0.5ex",
            VPos::Bottom => "-0.5ex",
        };
        let weight = match style.style() {
            FontStyle::Bold => " font-weight=\"bold\"",
            _ => "",
        };
        let rotate = match style.transform() {
            FontTransform::Rotate90 => format!(" transform=\"rotate(90, {x}, {y})\""),
            FontTransform::Rotate180 => format!(" transform=\"rotate(180, {x}, {y})\""),
            FontTransform::Rotate270 => format!(" transform=\"rotate(270, {x}, {y})\""),
            _ => String::new(),
        };
        element(format!(
            "<text x=\"{x}\" y=\"{y}\" dy=\"{dy}\" text-anchor=\"{anchor}\" font-family=\"DejaVu Sans, sans-serif\" font-size=\"{}\" opacity=\"{}\" fill=\"{}\"{weight}{rotate}>{}\n</text>\n",
            style.size() / 1.24,
            c.alpha,
            colour(c),
            escape(text)
        ))
    }
}
