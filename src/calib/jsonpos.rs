//! Line numbers of the values in a JSON text, by path (`[1].channels.force_n.values[3]`),
//! so an error found on the parsed value can name the line of the file it came from.

use std::collections::HashMap;

/// Maps each value's path to the 1-based line its value starts on. The text
/// must be valid JSON (read it with serde_json first); on anything else the
/// map simply stops where the scan lost its way.
pub fn value_lines(text: &str) -> HashMap<String, usize> {
    let mut s = Scan {
        b: text.as_bytes(),
        i: 0,
        line: 1,
        out: HashMap::new(),
    };
    s.value(String::new());
    s.out
}

/// The line of `path` or of the nearest enclosing value the map holds.
pub fn line_of(lines: &HashMap<String, usize>, path: &str) -> Option<usize> {
    let mut p = path.to_string();
    loop {
        if let Some(&l) = lines.get(&p) {
            return Some(l);
        }
        if p.is_empty() {
            return None;
        }
        // drop the last `.key` or `[i]`
        let cut = p.rfind(['.', '[']).unwrap_or(0);
        p.truncate(cut);
    }
}

struct Scan<'a> {
    b: &'a [u8],
    i: usize,
    line: usize,
    out: HashMap<String, usize>,
}

impl Scan<'_> {
    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    fn ws(&mut self) {
        while let Some(c) = self.peek() {
            match c {
                b'\n' => self.line += 1,
                b' ' | b'\t' | b'\r' => {}
                _ => return,
            }
            self.i += 1;
        }
    }

    fn value(&mut self, path: String) {
        self.ws();
        self.out.insert(path.clone(), self.line);
        match self.peek() {
            Some(b'{') => self.object(&path),
            Some(b'[') => self.array(&path),
            Some(b'"') => {
                self.string();
            }
            Some(_) => {
                while let Some(c) = self.peek() {
                    if matches!(c, b',' | b']' | b'}' | b' ' | b'\t' | b'\r' | b'\n') {
                        break;
                    }
                    self.i += 1;
                }
            }
            None => {}
        }
    }

    /// A string at the cursor, decoded (keys need their text).
    fn string(&mut self) -> String {
        let start = self.i;
        self.i += 1;
        while let Some(c) = self.peek() {
            self.i += 1;
            match c {
                b'\\' => self.i += 1,
                b'"' => break,
                _ => {}
            }
        }
        let raw = &self.b[start..self.i.min(self.b.len())];
        std::str::from_utf8(raw)
            .ok()
            .and_then(|t| serde_json::from_str::<String>(t).ok())
            .unwrap_or_default()
    }

    fn object(&mut self, path: &str) {
        self.i += 1;
        loop {
            self.ws();
            match self.peek() {
                Some(b'}') => {
                    self.i += 1;
                    return;
                }
                Some(b',') => {
                    self.i += 1;
                    continue;
                }
                Some(b'"') => {}
                _ => return,
            }
            let key = self.string();
            self.ws();
            if self.peek() != Some(b':') {
                return;
            }
            self.i += 1;
            let p = if path.is_empty() {
                key
            } else {
                format!("{path}.{key}")
            };
            self.value(p);
        }
    }

    fn array(&mut self, path: &str) {
        self.i += 1;
        let mut k = 0usize;
        loop {
            self.ws();
            match self.peek() {
                Some(b']') => {
                    self.i += 1;
                    return;
                }
                Some(b',') => {
                    self.i += 1;
                    continue;
                }
                None => return,
                _ => {}
            }
            let before = self.i;
            self.value(format!("{path}[{k}]"));
            if self.i == before {
                return;
            }
            k += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_has_the_line_it_starts_on() {
        let text = "[\n {\"id\": \"a\",\n  \"channels\": {\"m\": {\"t_s\": [0,\n 1],\n \"values\": [2, \"x\\\"y\"]}}},\n {\"id\": \"b\"}\n]";
        let l = value_lines(text);
        assert_eq!(l[""], 1);
        assert_eq!(l["[0]"], 2);
        assert_eq!(l["[0].id"], 2);
        assert_eq!(l["[0].channels.m.t_s[0]"], 3);
        assert_eq!(l["[0].channels.m.t_s[1]"], 4);
        assert_eq!(l["[0].channels.m.values[1]"], 5);
        assert_eq!(l["[1].id"], 6);
        assert_eq!(line_of(&l, "[0].channels.m.values[7]"), Some(5));
        assert_eq!(line_of(&l, "[1].scalars.x"), Some(6));
        let obj = value_lines("{\n\"a\": {\"b\": [1,\n2]}}");
        assert_eq!(obj["a.b[1]"], 3);
    }
}
