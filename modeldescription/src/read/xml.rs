//! The positioned event reader: [`Parser`] over `quick_xml::Reader` knows the byte offset of
//! every start tag ([`Elem`]) and attribute value, and turns an offset into line and column for
//! its errors; attribute access (required, optional, numbers, enumerations, flags) with
//! positioned errors.

use crate::error::Error;
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::borrow::Cow;
use std::str::FromStr;

/// A start tag (`<X ...>` or `<X .../>`) with its position.
pub(super) struct Elem<'a> {
    pub(super) name: &'a str,
    /// Byte offset of `<`.
    pub(super) offset: usize,
    /// `<X/>`: no children follow.
    pub(super) empty: bool,
    /// (name, raw value, byte offset of value) in document order.
    pub(super) attrs: Vec<(&'a str, &'a str, usize)>,
}

pub(super) struct Parser<'a> {
    src: &'a str,
    reader: Reader<&'a [u8]>,
}

/// The sub-slice of `src` that `part` points into (quick-xml borrows from the input).
fn offset_in(src: &str, part: &[u8]) -> Option<usize> {
    let start = src.as_ptr() as usize;
    let p = part.as_ptr() as usize;
    (p >= start && p + part.len() <= start + src.len()).then(|| p - start)
}

impl<'a> Parser<'a> {
    pub(super) fn new(src: &'a str) -> Parser<'a> {
        let mut reader = Reader::from_str(src);
        let cfg = reader.config_mut();
        cfg.check_end_names = true;
        cfg.trim_text(false);
        Parser { src, reader }
    }

    pub(super) fn err(
        &self,
        offset: usize,
        element: &str,
        message: impl std::fmt::Display,
    ) -> Error {
        Error::at(self.src, offset, element, message)
    }

    /// The next event and the byte offset where it starts.
    pub(super) fn next(&mut self, element: &str) -> Result<(usize, Event<'a>), Error> {
        let offset = self.reader.buffer_position() as usize;
        match self.reader.read_event() {
            Ok(ev) => Ok((offset, ev)),
            Err(e) => Err(self.err(self.reader.error_position() as usize, element, e)),
        }
    }

    pub(super) fn elem(
        &self,
        start: &BytesStart<'a>,
        offset: usize,
        empty: bool,
    ) -> Result<Elem<'a>, Error> {
        let name_bytes = start.name().into_inner();
        let name = offset_in(self.src, name_bytes)
            .map(|o| &self.src[o..o + name_bytes.len()])
            .unwrap_or("?");
        let mut attrs = Vec::new();
        for a in start.attributes() {
            let a = a.map_err(|e| self.err(offset, name, e))?;
            let key = a.key.into_inner();
            let (Some(ko), Some(vo)) = (offset_in(self.src, key), offset_in(self.src, &a.value))
            else {
                return Err(self.err(offset, name, "attribute not borrowed from input"));
            };
            attrs.push((
                &self.src[ko..ko + key.len()],
                &self.src[vo..vo + a.value.len()],
                vo,
            ));
        }
        Ok(Elem {
            name,
            offset,
            empty,
            attrs,
        })
    }

    /// The next child element of `parent`, or `None` at its end tag.
    /// Whitespace, comments and processing instructions are skipped; other text is an error.
    pub(super) fn next_child(&mut self, parent: &Elem<'a>) -> Result<Option<Elem<'a>>, Error> {
        if parent.empty {
            return Ok(None);
        }
        loop {
            let (offset, ev) = self.next(parent.name)?;
            match ev {
                Event::Start(s) => return self.elem(&s, offset, false).map(Some),
                Event::Empty(s) => return self.elem(&s, offset, true).map(Some),
                Event::End(_) => return Ok(None),
                Event::Text(t) => {
                    if !t.iter().all(u8::is_ascii_whitespace) {
                        let text = String::from_utf8_lossy(&t);
                        return Err(self.err(
                            offset,
                            parent.name,
                            format!("unexpected text {:?}", text.trim()),
                        ));
                    }
                }
                Event::CData(_) => {
                    return Err(self.err(offset, parent.name, "unexpected CDATA section"))
                }
                Event::Comment(_) | Event::PI(_) => {}
                Event::Decl(_) | Event::DocType(_) => {
                    return Err(self.err(offset, parent.name, "unexpected declaration"))
                }
                Event::Eof => {
                    return Err(self.err(
                        parent.offset,
                        parent.name,
                        format!("<{}> is not closed before the end of the file", parent.name),
                    ))
                }
            }
        }
    }

    /// Skip the content of `e` (for elements whose content is not interpreted), returning the
    /// inner XML verbatim.
    pub(super) fn raw_content(&mut self, e: &Elem<'a>) -> Result<&'a str, Error> {
        if e.empty {
            return Ok("");
        }
        let name = quick_xml::name::QName(e.name.as_bytes());
        match self.reader.read_to_end(name) {
            Ok(span) => Ok(&self.src[span.start as usize..span.end as usize]),
            Err(err) => {
                let pos = self.reader.error_position() as usize;
                // Running off the end means this element was never closed: point at its start.
                let pos = if pos >= self.src.len() { e.offset } else { pos };
                Err(self.err(pos, e.name, err))
            }
        }
    }

    /// An element that must have no children.
    pub(super) fn no_children(&mut self, e: &Elem<'a>) -> Result<(), Error> {
        if let Some(c) = self.next_child(e)? {
            return Err(unexpected(self, &c, e.name));
        }
        Ok(())
    }
}

pub(super) fn unexpected(p: &Parser, c: &Elem, parent: &str) -> Error {
    p.err(
        c.offset,
        parent,
        format!("unexpected element <{}> in <{}>", c.name, parent),
    )
}

/// Attribute access with positioned errors.
impl<'a> Elem<'a> {
    pub(super) fn raw(&self, key: &str) -> Option<(&'a str, usize)> {
        self.attrs
            .iter()
            .find(|(k, _, _)| *k == key)
            .map(|&(_, v, o)| (v, o))
    }

    pub(super) fn opt_str(&self, p: &Parser, key: &str) -> Result<Option<String>, Error> {
        match self.raw(key) {
            None => Ok(None),
            Some((v, o)) => match quick_xml::escape::unescape(v) {
                Ok(s) => Ok(Some(s.into_owned())),
                Err(e) => Err(p.err(o, self.name, format!("attribute {key}: {e}"))),
            },
        }
    }

    pub(super) fn req_str(&self, p: &Parser, key: &str) -> Result<String, Error> {
        self.opt_str(p, key)?
            .ok_or_else(|| p.err(self.offset, self.name, format!("missing attribute {key}")))
    }

    /// Parse an attribute with `parse`, naming `what` (e.g. "an integer") when it fails.
    pub(super) fn opt_parse<T>(
        &self,
        p: &Parser,
        key: &str,
        what: &str,
        parse: impl Fn(&str) -> Option<T>,
    ) -> Result<Option<T>, Error> {
        match self.raw(key) {
            None => Ok(None),
            Some((v, o)) => {
                let text: Cow<str> = quick_xml::escape::unescape(v).unwrap_or(Cow::Borrowed(v));
                parse(text.trim()).map(Some).ok_or_else(|| {
                    p.err(
                        o,
                        self.name,
                        format!("attribute {key}=\"{text}\" is not {what}"),
                    )
                })
            }
        }
    }

    pub(super) fn opt_num<T: FromStr>(
        &self,
        p: &Parser,
        key: &str,
        what: &str,
    ) -> Result<Option<T>, Error> {
        self.opt_parse(p, key, what, |s| s.parse().ok())
    }

    pub(super) fn opt_f64(&self, p: &Parser, key: &str) -> Result<Option<f64>, Error> {
        // Rust's parser accepts xs:double's INF, -INF and NaN as well.
        self.opt_num(p, key, "a number")
    }

    pub(super) fn opt_i32(&self, p: &Parser, key: &str) -> Result<Option<i32>, Error> {
        self.opt_num(p, key, "an integer")
    }

    pub(super) fn opt_u32(&self, p: &Parser, key: &str) -> Result<Option<u32>, Error> {
        self.opt_num(p, key, "an unsigned integer")
    }

    pub(super) fn req_u32(&self, p: &Parser, key: &str) -> Result<u32, Error> {
        self.opt_u32(p, key)?
            .ok_or_else(|| p.err(self.offset, self.name, format!("missing attribute {key}")))
    }

    pub(super) fn opt_bool(&self, p: &Parser, key: &str) -> Result<Option<bool>, Error> {
        self.opt_parse(p, key, "a boolean (true/false)", |s| match s {
            "true" | "1" => Some(true),
            "false" | "0" => Some(false),
            _ => None,
        })
    }

    pub(super) fn flag(&self, p: &Parser, key: &str) -> Result<bool, Error> {
        Ok(self.opt_bool(p, key)?.unwrap_or(false))
    }

    /// An enumerated attribute: `values` maps the XML spelling to the value.
    pub(super) fn opt_enum<T: Copy>(
        &self,
        p: &Parser,
        key: &str,
        values: &[(&str, T)],
    ) -> Result<Option<T>, Error> {
        match self.raw(key) {
            None => Ok(None),
            Some((v, o)) => values
                .iter()
                .find(|(s, _)| *s == v)
                .map(|&(_, t)| Some(t))
                .ok_or_else(|| {
                    let allowed: Vec<&str> = values.iter().map(|(s, _)| *s).collect();
                    p.err(
                        o,
                        self.name,
                        format!(
                            "attribute {key}=\"{v}\" is not one of {}",
                            allowed.join(", ")
                        ),
                    )
                }),
        }
    }
}
