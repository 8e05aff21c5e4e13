//! Region growing over the 8-neighbours of a `width x height` grid: the one
//! flood fill behind `motion`'s candidates and `refine`'s walker region.
//! Iterative (an explicit stack, no recursion, so a large region cannot
//! overflow the call stack), in the caller's buffers (no allocation once
//! they have grown), `O(pixels reached)`.

/// Grows the region marked in `inside` from the pixels on `stack` (already
/// marked) through every 8-neighbour for which `accept` holds, marking each
/// one taken; `visit` sees every pixel popped, seeds included, once.
pub(crate) fn grow(
    width: usize,
    height: usize,
    inside: &mut [bool],
    stack: &mut Vec<usize>,
    mut accept: impl FnMut(usize) -> bool,
    mut visit: impl FnMut(usize),
) {
    while let Some(k) = stack.pop() {
        visit(k);
        let (i, j) = (k % width, k / width);
        for nj in j.saturating_sub(1)..=(j + 1).min(height - 1) {
            for ni in i.saturating_sub(1)..=(i + 1).min(width - 1) {
                let n = nj * width + ni;
                if !inside[n] && accept(n) {
                    inside[n] = true;
                    stack.push(n);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_region_grows_through_diagonals_and_stops_at_what_is_refused() {
        // 5 x 4, `#` accepted: the diagonal joins the two blobs, the
        // lone pixel at the right edge is not reached.
        let grid = [
            "##...", //
            "##..#", //
            "..#..", //
            "...##",
        ];
        let (w, h) = (5, 4);
        let accepted: Vec<bool> = grid
            .iter()
            .flat_map(|row| row.chars().map(|c| c == '#'))
            .collect();
        let mut inside = vec![false; w * h];
        inside[0] = true;
        let mut stack = vec![0];
        let mut visited = Vec::new();
        grow(
            w,
            h,
            &mut inside,
            &mut stack,
            |n| accepted[n],
            |k| visited.push(k),
        );
        visited.sort_unstable();
        assert_eq!(visited, vec![0, 1, 5, 6, 12, 18, 19]);
        assert!(!inside[9]);
        assert_eq!(inside.iter().filter(|&&x| x).count(), 7);
    }
}
